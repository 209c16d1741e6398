# The sensors-versus-UAV energy trade-off: the optimised scheme's min-max SN
# energy theta against the UAV's propulsion energy per mission, as the UAV energy budget
# planner.uav_energy_budget_j grows from about the least any flight q_0 -> q_F can use
# (14.75 kJ at T = 100 s, 17.77 kJ at T = 60 s: lower budgets are reported infeasible,
# with that least energy in the reason) to above the unconstrained optimum's (88.9 kJ
# at T = 100 s and 79.0 kJ at T = 60 s, measured from the default and the straight start
# alike: among designs of equal theta the planner takes the least UAV energy). Paper
# scenario otherwise.
#   wsnsim sweep configs/pareto.yaml --out runs/pareto --workers 2
seed: 2018
sensors:
  positions_m: [[-600, 400], [-300, -500], [200, 500], [600, -400]]
  data_bits: 10.0e6        # S_k
  tx_power_w: 0.1          # P_k
uav:
  altitude_m: 100.0        # H
  max_speed_mps: 50.0      # V_max
  start_m: [-800.0, 0.0]   # q_0
  end_m: [800.0, 0.0]      # q_F
  max_accel_mps2: null     # unlimited, as in the paper
mission:
  duration_s: 100.0        # T
  slot_s: 0.5              # delta_t
  blocks_per_slot: 100     # L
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
  tolerance: 1.0e-4        # kappa: a front of 18 designs in minutes (the paper's 1e-5 is slower)
  tie_break: uav_energy     # among designs of equal theta the least UAV energy
                           # (T = 100 s: 88.91 kJ, not 125.4; 0.34 s, not 0.06 s)
sweep:
  axes:
    mission.duration_s: [100.0, 60.0]
    planner.uav_energy_budget_j: [14800, 16000, 18000, 20000, 30000, 45000, 60000, 80000, 110000]
  figures:
    - {kind: front, x: planner.uav_energy_budget_j, name: front,
       title: "θ against the UAV's propulsion energy per mission"}
    - {kind: theta, x: planner.uav_energy_budget_j, name: theta_budget}
