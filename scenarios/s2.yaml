# Report scenario 2: start (125, 250) -> goal (425, 425) in cells (Table 5: best fitness 478.47, last generation 120).
name: s2
map: maps/lab.yaml
units: cells
start: [125, 250]
goal: [425, 425]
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
