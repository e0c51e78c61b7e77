# Fixed start/goal pairs (metres) made by scripts/make_benchmark_pairs.py; geodesic_m by fast marching.
units: metres
margin_m: 0.03
maps:
  linorobot_lab:
    map:
      file: maps/ros_linorobot_lab/lab.yaml
    pairs:
    - start:
      - 2.825
      - 7.925
      goal:
      - 5.075
      - -1.025
      geodesic_m: 9.6139
    - start:
      - 2.575
      - 6.525
      goal:
      - 10.975
      - -1.075
      geodesic_m: 12.5036
    - start:
      - -3.625
      - 8.025
      goal:
      - 6.125
      - 5.825
      geodesic_m: 10.2973
    - start:
      - 12.375
      - -1.275
      goal:
      - 1.425
      - 9.875
      geodesic_m: 15.7721
    - start:
      - 3.625
      - 1.275
      goal:
      - -3.175
      - 5.675
      geodesic_m: 8.1617
  nav2_depot:
    map:
      file: maps/ros_nav2_depot/depot.yaml
    pairs:
    - start:
      - 29.075
      - 9.525
      goal:
      - 11.625
      - 11.625
      geodesic_m: 17.705
    - start:
      - 12.325
      - 10.075
      goal:
      - 3.775
      - 12.675
      geodesic_m: 9.0129
    - start:
      - 11.725
      - 10.225
      goal:
      - 25.075
      - 7.475
      geodesic_m: 13.6487
    - start:
      - 27.725
      - 1.675
      goal:
      - 10.225
      - 7.275
      geodesic_m: 19.3463
    - start:
      - 26.575
      - 7.875
      goal:
      - 16.975
      - 9.425
      geodesic_m: 9.7412
  tb3_world:
    map:
      file: maps/ros_tb3_world/map.yaml
    pairs:
    - start:
      - -0.125
      - 2.075
      goal:
      - -1.475
      - -1.225
      geodesic_m: 3.7782
    - start:
      - 1.675
      - -1.275
      goal:
      - 0.225
      - -0.575
      geodesic_m: 1.8198
    - start:
      - -2.125
      - -0.175
      goal:
      - -0.425
      - 1.975
      geodesic_m: 2.8652
    - start:
      - -1.375
      - 0.425
      goal:
      - 0.325
      - -0.325
      geodesic_m: 2.1171
    - start:
      - 0.125
      - -2.275
      goal:
      - -1.925
      - -0.625
      geodesic_m: 2.6888
  dao_arena:
    map:
      file: maps/movingai_dao_arena/arena.map
      resolution: 0.5
    pairs:
    - start:
      - 5.75
      - 10.75
      goal:
      - 12.25
      - 5.75
      geodesic_m: 8.5481
    - start:
      - 7.75
      - 4.25
      goal:
      - 11.25
      - 17.75
      geodesic_m: 14.1837
    - start:
      - 1.75
      - 1.75
      goal:
      - 16.25
      - 9.25
      geodesic_m: 16.4223
    - start:
      - 9.75
      - 19.25
      goal:
      - 19.75
      - 13.75
      geodesic_m: 11.6869
    - start:
      - 15.75
      - 22.25
      goal:
      - 16.75
      - 10.25
      geodesic_m: 12.2724
  room-32-32-4:
    map:
      file: maps/movingai_mapf_room-32-32-4/room-32-32-4.map
      resolution: 0.5
    pairs:
    - start:
      - 10.75
      - 5.25
      goal:
      - 7.25
      - 0.75
      geodesic_m: 8.1327
    - start:
      - 1.25
      - 11.25
      goal:
      - 12.25
      - 11.25
      geodesic_m: 12.7003
    - start:
      - 15.25
      - 11.25
      goal:
      - 10.75
      - 4.75
      geodesic_m: 9.3591
    - start:
      - 10.75
      - 2.75
      goal:
      - 11.75
      - 12.25
      geodesic_m: 10.2208
    - start:
      - 9.75
      - 8.25
      goal:
      - 3.75
      - 15.25
      geodesic_m: 10.9022
  8room_000:
    map:
      file: maps/movingai_rooms_8room_000/8room_000.map
      resolution: 0.5
    pairs:
    - start:
      - 199.75
      - 241.75
      goal:
      - 211.25
      - 226.75
      geodesic_m: 33.7131
    - start:
      - 138.75
      - 21.75
      goal:
      - 153.25
      - 23.25
      geodesic_m: 21.1393
    - start:
      - 9.25
      - 44.25
      goal:
      - 24.75
      - 48.25
      geodesic_m: 26.2561
    - start:
      - 186.75
      - 19.25
      goal:
      - 177.75
      - 29.75
      geodesic_m: 36.0434
    - start:
      - 223.25
      - 10.75
      goal:
      - 200.75
      - 28.75
      geodesic_m: 34.8888
