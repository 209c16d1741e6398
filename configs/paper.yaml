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
# ---------------------------------------------------------------- simulation (not in the paper)
# The paper stops at the design energy theta. `wsnsim run` also flies the three plans
# mission after mission in the discrete-event simulator until every SN's battery is
# empty, so the lifetime the design buys is visible. None of this changes the plans.
radio:
  # The paper counts only the radiated P_k. A real SN radio draws more: the realistic
  # profile's sourced numbers (PA efficiency 0.425 and 88 mW circuit power while
  # transmitting, so 0.32 W for P_k = 0.1 W; LoRa standby, sleep and a wake-up receiver;
  # sources in wsnsim.config.RADIO_PROFILES).
  profile: realistic
battery:
  # A 100 mAh, 3.7 V lithium-polymer cell, the small end of what powers a LoRa-class SN:
  # 0.1 A h x 3600 s/h x 3.7 V = 1332 J. Linear (an ideal tank) so the lifetime can be
  # checked by hand: capacity / energy drawn per mission. Small on purpose: every node is
  # dead within ~2,200 missions, simulated in a few seconds.
  kind: linear
  capacity_j: 1332.0
simulation:
  period_s: 3600.0         # one data-collection mission an hour
  missions: null           # no mission limit:
  until: all_dead          # run each scheme until its last SN is dead
