# The lifetime objective against the paper's (issue 10): the paper layout with heterogeneous
# batteries (node 0 holds half the charge of the others) and a tight mission time (T = 50 s),
# paper radio, linear batteries, hourly missions until the last node is dead. `optimized` is
# planned once for fresh batteries with the paper's objective; `adaptive` plans with the
# lifetime objective min max_k E_k / B_k and replans from what the nodes report
# (simulation.replan). First node dead: 30 missions (optimized) against 50 (adaptive), all
# of it the objective's: `optimized` with planner.objective: lifetime also lives 50, and
# the adaptive scheme never replans here, for the planner is told the true batteries and
# the world follows its model. Where the loop pays, the plan's model is wrong:
# configs/loop_capacity.yaml, loop_channel.yaml, loop_traffic.yaml (benchmarks/bench_loop.py).
#   wsnsim run configs/lifetime_adaptive.yaml --out runs/adaptive
seed: 2018
sensors:
  positions_m: [[-600, 400], [-300, -500], [200, 500], [600, -400]]
  data_bits: 10.0e6        # S_k per mission
  tx_power_w: 0.1          # P_k radiated (20 dBm)
uav:
  altitude_m: 100.0
  max_speed_mps: 50.0
  start_m: [-800.0, 0.0]
  end_m: [800.0, 0.0]
mission:
  duration_s: 50.0         # tight: the optimised design is far from every node's bound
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
  schemes: [optimized, adaptive, straight, static]
radio:
  profile: paper           # only the radiated energy: lifetimes checkable by hand
battery:
  kind: linear
  capacity_j: [10.0, 20.0, 20.0, 20.0]   # [0.5, 1, 1, 1] x 20 J
traffic:
  model: fixed
simulation:
  period_s: 3600.0
  missions: null
  until: all_dead
  arq: true
  transmit: backlog
  replan: {every_missions: null, on_death: true, on_drift: 0.1}   # the default rule
