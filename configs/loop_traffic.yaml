# Closed loop where the plan's model is wrong (3): node 0 offers 1.5 times the Poisson load
# the planner is told (simulation.traffic_scale), so under the open loop its queue grows.
# `adaptive` estimates each node's mean load per period (a z test against the Poisson
# model) and replans with node 0's data target for what it measured; node 0 carries its
# extra load itself: the other nodes keep the energy per mission the plan gave them.
# Paper layout, T = 50 s, paper radio, linear 36.45 J, until the last node is dead.
#   wsnsim run configs/loop_traffic.yaml --out runs/loop_traffic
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
  model: poisson
  rate_hz: 0.347222        # 1250 packets of 8000 bits an hour: 10 Mbit on average
  packet_bits: 8000.0
  design: quantile         # plan the 95 % quantile of the packets per period
  arq_margin: quantile     # and the margin for the outages
simulation:
  period_s: 3600.0
  missions: null
  until: all_dead
  arq: true
  transmit: backlog
  traffic_scale: [1.5, 1.0, 1.0, 1.0]   # the truth: node 0 senses 1.5 times the load
