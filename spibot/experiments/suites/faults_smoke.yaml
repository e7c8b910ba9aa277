# Faults smoke (CI): four reactions, one site each, one mission per type at --n 1: a silent
# servo bus, a dead IMU, the wire snapping in the lift and a 10 s radio outage in the grasp.
name: faults_smoke
description: "CI smoke of the faults campaign: 4 fault types on grass."
default_n: 1
config:
  max_sim_time_s: 150.0
  drone:
    max_attempts: 2
fault_matrix:
  types: [servo_bus_dead, imu_dead, wire_snap_lift, radio_outage_grasp]
  sites: [grass]
  drone_sites: []
