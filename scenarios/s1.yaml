# Report scenario 1: start (125, 25) -> goal (300, 350) in cells (Table 5: best fitness 434.59, last generation 100).
name: s1
map: maps/lab.yaml
units: cells
start: [125, 25]
goal: [300, 350]
robot:
  margin: 0.03
planner:
  preset: default
  seed: 1
controller:
  type: pid
sim:
  max_time: 120
  goal_tolerance: 0.05
