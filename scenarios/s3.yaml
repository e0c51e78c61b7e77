# Report scenario 3: start (90, 325) -> goal (75, 500) in cells (Table 5: best fitness 351.656, last generation 50).
name: s3
map: maps/lab.yaml
units: cells
start: [90, 325]
goal: [75, 500]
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
