# Zhan, Zeng and Zhang, IEEE WCL 2018, Fig. 2(a): min-max energy theta against
# the data size S_k = 1..20 Mbit (T = 100 s, eps = 1e-2), the three schemes and
# the lower bound.   wsnsim sweep configs/paper_fig2a.yaml --out runs/fig2a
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
sweep:
  axes:
    sensors.data_bits: {start: 1.0e6, stop: 20.0e6, num: 20}
  figures:
    - {kind: theta, x: sensors.data_bits, name: fig2a, title: "Fig. 2(a): θ versus Sₖ (ε = 0.01)"}
