# Zhan, Zeng and Zhang, IEEE WCL 2018, Fig. 2(b): min-max energy theta against
# the outage target eps from 1e-1 down to 1e-3, 20 values evenly spaced in log
# (T = 100 s, S_k = 10 Mbit).   wsnsim sweep configs/paper_fig2b.yaml --out runs/fig2b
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
    link.outage_target: {start: 1.0e-1, stop: 1.0e-3, num: 20, log: true}
  figures:
    - {kind: theta, x: link.outage_target, name: fig2b, title: "Fig. 2(b): θ versus ε (Sₖ = 10 Mbit)"}
