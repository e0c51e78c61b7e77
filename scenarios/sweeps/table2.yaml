# The report's Table 2 question (§6.2), asked of Optuna: which population, mutation rate
# and width and crossover rate does the report's own GA (the `seed` preset: random
# initial population, 100-300 generations) do best with, and by how much?
#   gaplan-tune scenarios/sweeps/table2.yaml --workers 2
# Tuned on s1-s3 and one benchmark pair of the TB3 world, seeds 1-2; the best, the
# report's Table 2 (`seed`) and the project's `default` are then set side by side on
# those and on a holdout nobody tuned on (other seeds, other maps).
name: table2
scenarios: [../s1.yaml, ../s2.yaml, ../s3.yaml]
problems:
  - {map: ../maps/ros_tb3_world/map.yaml, random: 1, name: tb3_world}
seeds: [1, 2]
set: [planner.preset=seed]
params:
  planner.population: {int: [10, 120]}
  planner.mutation_rate: {float: [0.01, 0.5]}
  planner.mutation_width: {float: [0.05, 2.0], log: true}
  planner.crossover_rate: {float: [0.3, 1.0]}
objective: median_ratio
trials: 30
sampler_seed: 0
compare: [{name: seed (Table 2), set: []}, {name: default, set: [planner.preset=default]}]
holdout:
  scenarios: [../s1.yaml, ../s2.yaml, ../s3.yaml]
  problems:
    - {map: ../maps/ros_linorobot_lab/lab.yaml, random: 1, name: linorobot_lab}
    - {map: {file: ../maps/movingai_rooms_8room_000/8room_000.map, resolution: 0.5}, random: 1, name: 8room_000}
  seeds: {count: 3, first: 101}
