<!-- AmigoBot (MobileRobots/Adept), differential drive. Robot only: scenes add floor, light and walls.
     Every number and its source: models/README.md. Frame: x forward, y left, z up; the body frame sits on
     the wheel axle, midway between the wheels, at axle height. -->
<mujoco model="amigobot">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic"/>

  <!-- numbers the robot's software needs that no geom holds (models/README.md):
       ARIA amigo DistConvFactor (wheel travel per encoder tick, m) and RobotRadius (m) -->
  <custom>
    <numeric name="aria_tick_m" data="0.0005083"/>
    <numeric name="aria_robot_radius_m" data="0.18"/>
  </custom>

  <default>
    <default class="amigobot">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="collision">
        <geom group="3" friction="0.8 0.005 0.0001"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" damping="0.001" armature="0.002" frictionloss="0.0005"/>
        <!-- stiff contact (time constant 2 timesteps): the default soft contact sinks the wheel
             0.26 mm, shrinking its rolling radius by 0.5 % against what odometry assumes -->
        <geom type="ellipsoid" size="0.05 0.0125 0.05" friction="1.0 0.005 0.0001" condim="3" group="3" solref="0.004 1"/>
      </default>
      <default class="skid">
        <!-- priority 1 makes its zero friction win against the floor's -->
        <geom type="sphere" friction="0 0 0" priority="1" condim="1" group="3"/>
      </default>
      <default class="sonar">
        <site type="box" size="0.006 0.012 0.008" rgba="0.85 0.75 0.2 1" group="2"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="body_red" rgba="0.72 0.08 0.06 1"/>
    <material name="tyre" rgba="0.08 0.08 0.08 1"/>
    <material name="caster_grey" rgba="0.6 0.6 0.6 1"/>
    <!-- MobileSim's amigo outline: octagon 0.33 x 0.279 m, origin offset -0.01 m; chamfers keep the
         corners near ARIA's RobotRadius. Prism from z -0.02 to 0.09 (0.03 to 0.14 m above the floor). -->
    <mesh name="body_octagon" vertex="
      0.155 0.072 -0.02   0.155 -0.072 -0.02   0.104 -0.1395 -0.02  -0.124 -0.1395 -0.02
     -0.175 -0.072 -0.02 -0.175 0.072 -0.02   -0.124 0.1395 -0.02    0.104 0.1395 -0.02
      0.155 0.072 0.09    0.155 -0.072 0.09    0.104 -0.1395 0.09   -0.124 -0.1395 0.09
     -0.175 -0.072 0.09  -0.175 0.072 0.09    -0.124 0.1395 0.09     0.104 0.1395 0.09"/>
  </asset>

  <worldbody>
    <body name="base" pos="0 0 0.05" childclass="amigobot">
      <freejoint name="root"/>
      <!-- 3.3 kg chassis (3.6 kg with wheels); centre of mass 3 cm behind the axle, over the caster side -->
      <inertial pos="-0.03 0 0.02" mass="3.3" diaginertia="0.0240 0.0327 0.0512"/>
      <!-- collision bits: 1 the floor and what rolls on it, 2 the walls and the body (models/README.md) -->
      <geom name="body_collision" class="collision" type="mesh" mesh="body_octagon" contype="3" conaffinity="3"/>
      <geom name="body_visual" class="visual" type="mesh" mesh="body_octagon" material="body_red"/>
      <geom name="rear_caster" class="skid" size="0.02" pos="-0.13 0 -0.03" material="caster_grey"/>
      <!-- anti-tip skid, 8 mm off the floor: touches only if the robot pitches forward
           (at 3 mm a 10 % smaller wheel let the robot rock onto it, lifting the other wheel) -->
      <geom name="front_skid" class="skid" size="0.015" pos="0.12 0 -0.027" material="caster_grey"/>

      <site name="imu" pos="0 0 0.03" size="0.01" group="4"/>
      <site name="origin" pos="0 0 0" size="0.005" group="4"/>

      <!-- the eight sonar transducers (ARIA amigo-sh: x mm, y mm, heading deg); rangefinders look along +z -->
      <site name="sonar_0" class="sonar" pos="0.070 0.100 0.04" zaxis="0 1 0"/>
      <site name="sonar_1" class="sonar" pos="0.125 0.075 0.04" zaxis="0.75471 0.65606 0"/>
      <site name="sonar_2" class="sonar" pos="0.144 0.030 0.04" zaxis="0.96593 0.25882 0"/>
      <site name="sonar_3" class="sonar" pos="0.144 -0.030 0.04" zaxis="0.96593 -0.25882 0"/>
      <site name="sonar_4" class="sonar" pos="0.120 -0.075 0.04" zaxis="0.75471 -0.65606 0"/>
      <site name="sonar_5" class="sonar" pos="0.070 -0.100 0.04" zaxis="0 -1 0"/>
      <site name="sonar_6" class="sonar" pos="-0.146 -0.058 0.04" zaxis="-0.81915 -0.57358 0"/>
      <site name="sonar_7" class="sonar" pos="-0.146 0.058 0.04" zaxis="-0.81915 0.57358 0"/>

      <body name="left_wheel" pos="0 0.0909 0">
        <inertial pos="0 0 0" mass="0.15" diaginertia="0.000102 0.0001875 0.000102"/>
        <joint name="left_wheel" class="wheel"/>
        <geom name="left_wheel_collision" class="wheel"/>
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.05 0.0125" zaxis="0 1 0" material="tyre"/>
      </body>
      <body name="right_wheel" pos="0 -0.0909 0">
        <inertial pos="0 0 0" mass="0.15" diaginertia="0.000102 0.0001875 0.000102"/>
        <joint name="right_wheel" class="wheel"/>
        <geom name="right_wheel_collision" class="wheel"/>
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.05 0.0125" zaxis="0 1 0" material="tyre"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_wheel_motor" joint="left_wheel" gear="1" ctrlrange="-0.3 0.3"/>
    <motor name="right_wheel_motor" joint="right_wheel" gear="1" ctrlrange="-0.3 0.3"/>
  </actuator>

  <sensor>
    <jointpos name="left_wheel_encoder" joint="left_wheel"/>
    <jointpos name="right_wheel_encoder" joint="right_wheel"/>
    <jointvel name="left_wheel_speed" joint="left_wheel"/>
    <jointvel name="right_wheel_speed" joint="right_wheel"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <framepos name="base_pos" objtype="xbody" objname="base"/>
    <framequat name="base_quat" objtype="xbody" objname="base"/>
    <rangefinder name="sonar_0" site="sonar_0" cutoff="5"/>
    <rangefinder name="sonar_1" site="sonar_1" cutoff="5"/>
    <rangefinder name="sonar_2" site="sonar_2" cutoff="5"/>
    <rangefinder name="sonar_3" site="sonar_3" cutoff="5"/>
    <rangefinder name="sonar_4" site="sonar_4" cutoff="5"/>
    <rangefinder name="sonar_5" site="sonar_5" cutoff="5"/>
    <rangefinder name="sonar_6" site="sonar_6" cutoff="5"/>
    <rangefinder name="sonar_7" site="sonar_7" cutoff="5"/>
  </sensor>
</mujoco>
