# A 3.7 m errand through the TurtleBot3 world, a ROS SLAM map (cartographer, 0.05 m/cell)
# of a hexagonal arena with nine pillars: the first of its fixed benchmark pairs
# (scenarios/benchmark_pairs.yaml).
name: tb3_world
map: maps/ros_tb3_world/map.yaml
units: metres
start: [-0.125, 2.075]
goal: [-1.475, -1.225]
planner:
  preset: default
  seed: 1
controller:
  type: pid
sim:
  max_time: 60
