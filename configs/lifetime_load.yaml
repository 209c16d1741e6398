# Network lifetime against the offered load: configs/lifetime.yaml (paper layout, ESP8266
# radio at +18.5 dBm, 100 mAh KiBaM cell, hourly missions) with Poisson traffic at 1/10, 1/2 and 1 times
# the rate that fills S_k per period (10 Mbit / (3600 s x 8000 bit) = 0.3472 packets/s).
# Each node sends only what it holds (simulation.transmit: backlog), so its TX energy and
# its lifetime follow the load; the plan is the same in every cell (designed for S_k).
#   wsnsim sweep configs/lifetime_load.yaml --out runs/lifetime_load
seed: 2018
sensors:
  positions_m: [[-600, 400], [-300, -500], [200, 500], [600, -400]]
  data_bits: 10.0e6        # S_k per mission
  tx_power_w: 0.0708       # P_k radiated: 18.5 dBm, the ESP8266's 11 Mbit/s level
uav:
  altitude_m: 100.0
  max_speed_mps: 50.0
  start_m: [-800.0, 0.0]
  end_m: [800.0, 0.0]
mission:
  duration_s: 100.0
  slot_s: 0.5
  blocks_per_slot: 100
link:
  bandwidth_hz: 1.0e6
  ref_gain_db: -60.0
  noise_dbm: -110.0
  snr_gap_db: 7.0
  pathloss_exponent: 2.0
  outage_target: 1.0e-2
  fading: {model: rician, k_factor: 10.0}
planner:
  schemes: [optimized, straight, static]
radio:
  # Espressif ESP8266 (datasheet values and source: wsnsim.energy.radios): the paper's
  # 1 MHz link at up to ~5.1 Mbit/s needs a Wi-Fi-class radio; at +18.5 dBm (802.11b,
  # at most 11 Mbit/s) it runs it, and all three schemes stay feasible.
  profile: esp8266
battery:
  # A 100 mAh, 3.7 V lithium-polymer cell: 0.1 A h x 3600 s/h x 3.7 V = 1332 J, with the
  # KiBaM parameters of a Li-ion cell (c = 0.625, k = 4.5e-5 /s: Jongerden & Haverkort,
  # IET Software 3(6), 2009; see wsnsim.energy.KiBaM).
  kind: kibam
  capacity_j: 1332.0
  c: 0.625
  k_per_s: 4.5e-5
traffic:
  model: poisson
  rate_hz: 0.3472222222222222  # packets/s per node: fills S_k per period on average
  packet_bits: 8000
simulation:
  period_s: 3600.0         # one mission an hour
  missions: null
  until: first_dead        # every cell runs until its first node is dead
  arq: true
  transmit: backlog
sweep:
  simulate: true
  axes:
    traffic.rate_hz: [0.03472222222222222, 0.1736111111111111, 0.3472222222222222]
  figures:
    - {kind: lifetime, x: traffic.rate_hz, name: lifetime_load,
       title: "Lifetime against the offered load (Poisson, backlog transmit)"}
