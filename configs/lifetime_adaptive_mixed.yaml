# Closed loop against open loop in a mixed case (issue 10): the paper layout with a
# datasheet radio (ESP8266, wsnsim.energy.radios), KiBaM batteries of which node 0 holds
# half the charge, Poisson traffic planned at its 95 % quantile with the ARQ margin, Rician
# fading with outages retransmitted (ARQ), hourly missions until the last node is dead.
# Sleep is 80 % of a node's draw here (10.7 J an hour against about 2.7 J of TX), so the
# lifetime objective can spare the half battery little: node 0's TX at its lower bound
# still leaves it ~56 missions. Measured (seed 2018): first / half / last node dead, missions,
# optimized 51/102/102, adaptive 55/102/102 (1 replan, at node 0's death), straight
# 44/82/89, static 34/66/79. The first death's gain (51 -> 55) is the lifetime objective's:
# `optimized` with planner.objective: lifetime gives 55/99/99; the loop's replan at node
# 0's death, which takes it out of the design, gives the last nodes 102 missions, not 99.
#   wsnsim run configs/lifetime_adaptive_mixed.yaml --out runs/adaptive_mixed
seed: 2018
sensors:
  positions_m: [[-600, 400], [-300, -500], [200, 500], [600, -400]]
  data_bits: 10.0e6        # S_k: the mean of the Poisson traffic below (1250 packets/h)
  tx_power_w: 0.0708       # P_k radiated: 18.5 dBm, the ESP8266's 11 Mbit/s level
uav:
  altitude_m: 100.0
  max_speed_mps: 50.0
  start_m: [-800.0, 0.0]
  end_m: [800.0, 0.0]
mission:
  duration_s: 55.0         # tight (50 s would leave the static baseline infeasible)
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
  profile: esp8266
battery:
  kind: kibam
  capacity_j: [666.0, 1332.0, 1332.0, 1332.0]   # [0.5, 1, 1, 1] x 1332 J
traffic:
  model: poisson
  rate_hz: 0.347222        # 1250 packets of 8000 bits an hour: 10 Mbit
  packet_bits: 8000.0
  design: quantile         # plan the 95 % quantile of the packets per period
  arq_margin: quantile     # and enough that one mission delivers it w.p. 99 % despite outages
simulation:
  period_s: 3600.0
  missions: null
  until: all_dead
  arq: true
  transmit: backlog
  replan: {every_missions: null, on_death: true, on_drift: 0.1}   # the default rule
