# The issue-17 sweep: s1-s3 and one of the benchmark's random pairs on each shared map
# (names as scripts/bench.py gives them, so the pairs are the benchmark's own), 10 seeds,
# the shortest path against the quickest one: 10 cases x 2 settings x 10 seeds = 200 plans.
#   gaplan-sweep scenarios/sweeps/planners.yaml --workers 2
#   gaplan-sweep report runs/sweeps/planners
name: planners
scenarios: [../s1.yaml, ../s2.yaml, ../s3.yaml]
problems:
  - {map: ../maps/ros_linorobot_lab/lab.yaml, random: 1, name: linorobot_lab}
  - {map: ../maps/ros_nav2_depot/depot.yaml, random: 1, name: nav2_depot}
  - {map: ../maps/ros_tb3_world/map.yaml, random: 1, name: tb3_world}
  - {map: {file: ../maps/movingai_dao_arena/arena.map, resolution: 0.5}, random: 1, name: dao_arena}
  - {map: {file: ../maps/movingai_mapf_room-32-32-4/room-32-32-4.map, resolution: 0.5}, random: 1, name: room-32-32-4}
  - {map: {file: ../maps/movingai_rooms_8room_000/8room_000.map, resolution: 0.5}, random: 1, name: 8room_000}
  - {map: ../maps/lab.yaml, random: 1, name: lab}
seeds: {count: 10}
grid: {planner.objective: [length, time]}
sim: false
