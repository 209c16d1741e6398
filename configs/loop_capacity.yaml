# Closed loop where the plan's model is wrong (1): each node's true battery capacity is the
# rated 36.45 J times a factor drawn from the seed (normal, mean 1, sd 0.25, clipped to
# [0.3, 1.7]; simulation.capacity_spread) and the planner is told only the rated value.
# Paper layout, T = 50 s (the optimised design sits above the nodes' lower bounds), paper
# radio, linear batteries, hourly missions until the last node is dead. `optimized` with
# the lifetime objective is the open-loop baseline with the same objective and knowledge;
# `adaptive` learns each capacity from metered energy against its fuel gauge and replans.
#   wsnsim run configs/loop_capacity.yaml --out runs/loop_capacity
seed: 2018
sensors:
  positions_m: [[-600, 400], [-300, -500], [200, 500], [600, -400]]
  data_bits: 10.0e6
  tx_power_w: 0.1
uav:
  altitude_m: 100.0
  max_speed_mps: 50.0
  start_m: [-800.0, 0.0]
  end_m: [800.0, 0.0]
mission:
  duration_s: 50.0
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
  schemes: [optimized, adaptive]
  objective: lifetime
radio:
  profile: paper
battery:
  kind: linear
  capacity_j: 36.45        # rated: what the planner is told
traffic:
  model: fixed
simulation:
  period_s: 3600.0
  missions: null
  until: all_dead
  arq: true
  transmit: backlog
  capacity_spread: 0.25    # the truth: nodes.csv lists each node's capacity
