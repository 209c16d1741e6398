# Several UAVs collecting together: theta, the UAVs' propulsion energy and the first
# node's death against the number of UAVs U = 1..4, on 20 random nodes in a 1.6 km
# square, T = 60 s (one UAV is above the lower bound there). Every UAV starts at
# (-800, 0) and ends at (800, 0), side by side uav.min_separation_m apart.
#   wsnsim sweep configs/multi_uav.yaml --out runs/multi_uav --workers 2
seed: 2018
sensors:
  random: {count: 20, side_m: 1600.0, seed: 3}
  data_bits: 2.0e6         # S_k
  tx_power_w: 0.1          # P_k
uav:
  count: 1
  altitude_m: 100.0        # H
  max_speed_mps: 50.0      # V_max
  start_m: [-800.0, 0.0]   # q_0 of every UAV
  end_m: [800.0, 0.0]      # q_F of every UAV
  min_separation_m: 10.0
mission:
  duration_s: 60.0         # T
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
  tolerance: 1.0e-3        # kappa: the four designs in about a minute
battery:
  kind: linear
  capacity_j: 36.45        # a 10 F, 2.7 V supercapacitor
radio: {profile: paper}
simulation:
  period_s: 3600.0
  until: first_dead
  missions: null
sweep:
  axes:
    uav.count: [1, 2, 3, 4]
  simulate: true
  figures:
    - {kind: theta, x: uav.count, name: theta_uavs, title: "θ against the number of UAVs"}
    - {kind: uav_energy, x: uav.count, name: uav_energy_uavs,
       title: "UAVs' propulsion energy per mission"}
    - {kind: lifetime, x: uav.count, name: lifetime_uavs, title: "first node's death"}
