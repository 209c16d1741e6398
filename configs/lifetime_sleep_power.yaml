# Network lifetime (first node dead, in missions and days) of the three schemes
# against the SNs' sleep power, on the paper's scenario with hourly missions, the
# ESP8266 radio at +18.5 dBm written as a custom radio (its datasheet draw at that
# power, idle and wake-up: wsnsim.energy.radios) with its sleep power swept from
# 1 uW to 10 mW (its deep sleep is 33 uW, its standby 3 mW), and two AA cells.   wsnsim sweep configs/lifetime_sleep_power.yaml --out runs/lifetime_sleep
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
  profile: custom          # the ESP8266 at 18.5 dBm, its sleep power swept
  pa_efficiency: 1.0
  tx_circuit_power_w: 0.5793       # 3.3 V x 197 mA = 0.6501 W drawn at 0.0708 W radiated
  idle_power_w: 0.00297            # standby, 3.3 V x 0.9 mA
  wakeup_receiver_power_w: 0.0
  wakeup_s: 0.002                  # "wake up and transmit packets in < 2 ms"
  wakeup_power_w: 0.198            # at the RX current, 3.3 V x 60 mA
  sleep_power_w: 0.00297           # swept below
battery: {kind: linear, capacity_j: 18720.0, chemistry: alkaline}  # two AA cells (Castalia)
simulation:
  missions: null           # run every scheme until its first node is dead
  until: first_dead
  period_s: 3600.0         # one mission an hour
sweep:
  simulate: true
  axes:
    radio.sleep_power_w: {start: 1.0e-6, stop: 1.0e-2, num: 9, log: true}
  figures:
    - {kind: lifetime, x: radio.sleep_power_w, name: lifetime_sleep_power,
       title: "Lifetime against sleep power (hourly missions, 2 AA)"}
