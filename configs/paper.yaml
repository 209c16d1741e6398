# Zhan, Zeng and Zhang, IEEE WCL 2018, Section IV. SN positions from the public
# MATLAB/CVX reproduction (JSLee121230/Energy-Ef-cient-Data-Collection-in-UAV-
# Enabled-Wireless-Sensor-Network, src/parameter_setting.m).
seed: 2018
sensors:
  positions_m: [[-600, 400], [-300, -500], [200, 500], [600, -400]]
  data_bits: 10.0e6        # S_k: scalar or one per node
  tx_power_w: 0.1          # P_k: scalar or one per node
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
  initial_trajectory: straight   # the paper's start (the default, best, also tries others)
# ---------------------------------------------------------------- simulation (not in the paper)
# The paper stops at the design energy theta. `wsnsim run` also flies the three plans
# mission after mission in the discrete-event simulator until every SN's battery is
# empty, so the lifetime each design buys is visible. None of this changes the plans.
radio:
  # The paper's energy model: only the radiated P_k counts (no circuit, idle or sleep
  # draw), so a mission draws exactly the plan's energy and the lifetime is the battery
  # over theta. Drawn energies of real radios: the cc2420/nrf24l01p/esp8266 profiles
  # (configs/lifetime*.yaml), which need links those radios can run.
  profile: paper
battery:
  # A 10 F, 2.7 V supercapacitor, the store of an energy-harvesting SN, full at the
  # start: C V^2 / 2 = 10 x 2.7^2 / 2 = 36.45 J, all usable, no harvesting and no
  # self-discharge. Linear (an ideal tank), so the lifetime checks by hand:
  # 36.45 J / 0.1785 J = 204.2 missions for the optimised design. Small on purpose:
  # every node of every scheme is dead within ~200 missions, simulated in a second.
  kind: linear
  capacity_j: 36.45
simulation:
  period_s: 3600.0         # one data-collection mission an hour
  missions: null           # no mission limit:
  until: all_dead          # each scheme runs until its last SN is dead
  delay: true              # per-packet delay and age of information (delay.csv, delay.png)
