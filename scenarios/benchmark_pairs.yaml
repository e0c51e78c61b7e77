# Fixed start/goal pairs (metres) made by scripts/make_benchmark_pairs.py; lengths exact (tangent graph):
# shortest_m at the robot's radius 0.21 m, reference_m at the judge's 0.20 m.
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
      shortest_m: 9.57141
      reference_m: 9.56525
    - start:
      - 2.575
      - 6.525
      goal:
      - 10.975
      - -1.075
      shortest_m: 12.42576
      reference_m: 12.4121
    - start:
      - -3.625
      - 8.025
      goal:
      - 6.125
      - 5.825
      shortest_m: 10.24283
      reference_m: 10.23403
    - start:
      - 12.375
      - -1.275
      goal:
      - 1.425
      - 9.875
      shortest_m: 15.72722
      reference_m: 15.721
    - start:
      - 3.625
      - 1.275
      goal:
      - -3.175
      - 5.675
      shortest_m: 8.15051
      reference_m: 8.1482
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
      shortest_m: 17.68018
      reference_m: 17.67378
    - start:
      - 12.325
      - 10.075
      goal:
      - 3.775
      - 12.675
      shortest_m: 8.9984
      reference_m: 8.99606
    - start:
      - 11.725
      - 10.225
      goal:
      - 25.075
      - 7.475
      shortest_m: 13.63362
      reference_m: 13.63252
    - start:
      - 27.725
      - 1.675
      goal:
      - 10.225
      - 7.275
      shortest_m: 19.24881
      reference_m: 19.22692
    - start:
      - 26.575
      - 7.875
      goal:
      - 16.975
      - 9.425
      shortest_m: 9.731
      reference_m: 9.72987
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
      shortest_m: 3.68685
      reference_m: 3.67364
    - start:
      - 1.675
      - -1.275
      goal:
      - 0.225
      - -0.575
      shortest_m: 1.76075
      reference_m: 1.75113
    - start:
      - -2.125
      - -0.175
      goal:
      - -0.425
      - 1.975
      shortest_m: 2.8298
      reference_m: 2.82472
    - start:
      - -1.375
      - 0.425
      goal:
      - 0.325
      - -0.325
      shortest_m: 2.00239
      reference_m: 1.98571
    - start:
      - 0.125
      - -2.275
      goal:
      - -1.925
      - -0.625
      shortest_m: 2.66492
      reference_m: 2.66157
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
      shortest_m: 8.49679
      reference_m: 8.4915
    - start:
      - 7.75
      - 4.25
      goal:
      - 11.25
      - 17.75
      shortest_m: 14.16584
      reference_m: 14.16183
    - start:
      - 1.75
      - 1.75
      goal:
      - 16.25
      - 9.25
      shortest_m: 16.39867
      reference_m: 16.39428
    - start:
      - 9.75
      - 19.25
      goal:
      - 19.75
      - 13.75
      shortest_m: 11.66184
      reference_m: 11.65759
    - start:
      - 15.75
      - 22.25
      goal:
      - 16.75
      - 10.25
      shortest_m: 12.24039
      reference_m: 12.23653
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
      shortest_m: 7.88843
      reference_m: 7.84623
    - start:
      - 1.25
      - 11.25
      goal:
      - 12.25
      - 11.25
      shortest_m: 12.28801
      reference_m: 12.23158
    - start:
      - 15.25
      - 11.25
      goal:
      - 10.75
      - 4.75
      shortest_m: 9.10651
      reference_m: 9.05832
    - start:
      - 10.75
      - 2.75
      goal:
      - 11.75
      - 12.25
      shortest_m: 10.1159
      reference_m: 10.09562
    - start:
      - 9.75
      - 8.25
      goal:
      - 3.75
      - 15.25
      shortest_m: 10.4118
      reference_m: 10.34538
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
      shortest_m: 32.41458
      reference_m: 32.30242
    - start:
      - 138.75
      - 21.75
      goal:
      - 153.25
      - 23.25
      shortest_m: 20.26934
      reference_m: 20.2057
    - start:
      - 9.25
      - 44.25
      goal:
      - 24.75
      - 48.25
      shortest_m: 25.22258
      reference_m: 25.13081
    - start:
      - 186.75
      - 19.25
      goal:
      - 177.75
      - 29.75
      shortest_m: 34.71991
      reference_m: 34.61494
    - start:
      - 223.25
      - 10.75
      goal:
      - 200.75
      - 28.75
      shortest_m: 33.55284
      reference_m: 33.44602
