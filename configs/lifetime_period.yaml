# Network lifetime (first node dead, in missions and days) of the three schemes
# against the mission period (one data collection every period_s), ESP8266 radio,
# two AA cells.   wsnsim sweep configs/lifetime_period.yaml --out runs/lifetime_period
seed: 2018
sensors:
  positions_m: [[-600, 400], [-300, -500], [200, 500], [600, -400]]
  data_bits: 10.0e6        # S_k: scalar or one per node
  tx_power_w: 0.0708       # P_k radiated: 18.5 dBm, the ESP8266's 11 Mbit/s level
uav:
  altitude_m: 100.0        # H
  max_speed_mps: 50.0      # V_max
  start_m: [-800.0, 0.0]   # q_0
  end_m: [800.0, 0.0]      # q_F
mission:
  duration_s: 100.0        # T
  slot_s: 0.5              # delta_t
  blocks_per_slot: 100     # L fading blocks per slot
link:
  bandwidth_hz: 1.0e6      # B
  ref_gain_db: -60.0       # beta_0 at 1 m
  noise_dbm: -110.0        # sigma^2
  snr_gap_db: 7.0          # Gamma
  pathloss_exponent: 2.0   # alpha
  outage_target: 1.0e-2    # epsilon
  fading: {model: rician, k_factor: 10.0}
planner:
  schemes: [optimized, straight, static]
radio:
  # Espressif ESP8266 (datasheet values and source: wsnsim.energy.radios): the paper's
  # 1 MHz link at up to ~5.1 Mbit/s needs a Wi-Fi-class radio; at +18.5 dBm (802.11b,
  # at most 11 Mbit/s) it runs it, and all three schemes stay feasible.
  profile: esp8266
battery: {kind: linear, capacity_j: 18720.0}  # two AA cells (Castalia)
simulation:
  missions: null           # run every scheme until its first node is dead
  until: first_dead
  period_s: 3600.0         # one mission an hour
sweep:
  simulate: true
  axes:
    simulation.period_s: [600, 1800, 3600, 10800, 21600, 43200, 86400]
  figures:
    - {kind: lifetime, x: simulation.period_s, name: lifetime_period,
       title: "Lifetime against the mission period (2 AA)"}
