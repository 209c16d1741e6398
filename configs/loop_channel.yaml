# Closed loop where the plan's model is wrong (2): the planner designs for Rician fading
# (K = 10) with the ARQ margin for its outage target (eps = 1 %), the real channel is
# Rayleigh, so a block fails 21 % of the time at the planned rates and the open loop's
# queues grow. `adaptive` estimates each node's outage rate, fits the Rician factor to it
# (K = 0 here) and replans at the rates that deliver the most bits per joule under the
# fitted law (outage target near 30 %), with the ARQ margin for that target. Paper layout,
# T = 50 s, paper radio, linear 36.45 J, until the last node is dead.
#   wsnsim run configs/loop_channel.yaml --out runs/loop_channel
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
  arq_margin: quantile     # stable queues when the channel is the planned one
simulation:
  period_s: 3600.0
  missions: null
  until: all_dead
  arq: true
  transmit: backlog
  fading: {model: rayleigh}   # the truth: no line of sight, far more outages (21 % at the planned rates)
