# A 30+ m errand across the Nav2 depot (a real SLAM map, 0.05 m/cell), corner to corner.
name: depot_30m
map: maps/ros_nav2_depot/depot.yaml
units: metres
start: [1.0, 0.6]
goal: [29.6, 14.6]
planner:
  preset: default
  seed: 1
controller:
  type: pid
sim:
  max_time: 180
