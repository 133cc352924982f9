<!-- Contextual primitives (Sec. 4.2, Fig. 7 of the paper): a table with a pole behind it,
     blocks on both. The hand starts low behind the table's back edge (keyframe `start`), so
     reaching a table block is a vertical arc over the edge, and reaching a pole block means
     going around the table's back corner. Goal sites `goal:<name>` carry the hand's position
     and orientation at the goal (5 cm from the block); `train_*` are demonstrated, `test_*`
     are generalised to, `test_far` is far from the training data.
     Obstacles: contype=1 conaffinity=2, so the arm (contype=2) collides with them. -->
<mujoco model="table">
  <include file="../arm/lwr.xml"/>
  <statistic center="0.45 0 0.3" extent="1.0"/>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.8" rgb2="0.95 0.95 0.97" width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.78 0.78 0.76" rgb2="0.68 0.68 0.66" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8" reflectance="0"/>
    <material name="wood" rgba="0.62 0.45 0.3 1"/>
    <material name="metal" rgba="0.55 0.57 0.6 1" specular="0.6"/>
    <material name="train" rgba="0.85 0.15 0.12 1"/>
    <material name="test" rgba="0.95 0.8 0.1 1"/>
  </asset>
  <default>
    <default class="obstacle">
      <geom contype="1" conaffinity="2" condim="3" group="0"/>
    </default>
    <default class="goal">
      <site type="sphere" size="0.012" group="4" rgba="0.1 0.8 0.2 0.6"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="1.5 -1.5 2.5" dir="-0.5 0.5 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <light name="fill" pos="-1 1 2" dir="0.4 -0.4 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="floor" class="obstacle"/>
    <camera name="overview" pos="2.000 -0.700 1.050" xyaxes="0.423 0.906 -0.000 -0.374 0.175 0.911" fovy="40"/>

    <body name="table" pos="0.67 -0.10 0" childclass="obstacle">
      <geom name="table_top" type="box" pos="0 0 0.285" size="0.13 0.40 0.015" material="wood"/>
      <geom name="table_leg_1" type="cylinder" fromto="-0.10 -0.37 0 -0.10 -0.37 0.27" size="0.02" material="wood"/>
      <geom name="table_leg_2" type="cylinder" fromto="0.10 -0.37 0 0.10 -0.37 0.27" size="0.02" material="wood"/>
      <geom name="table_leg_3" type="cylinder" fromto="-0.10 0.37 0 -0.10 0.37 0.27" size="0.02" material="wood"/>
      <geom name="table_leg_4" type="cylinder" fromto="0.10 0.37 0 0.10 0.37 0.27" size="0.02" material="wood"/>
    </body>

    <!-- The pole stands off the table's back corner, turned to face the robot base (radians:
         the arm's compiler sets angle="radian"); its brackets point at the base. -->
    <body name="pole" pos="0.72 0.56 0" euler="0 0 0.6610" childclass="obstacle">
      <geom name="pole_rod" type="cylinder" fromto="0 0 0 0 0 0.62" size="0.02" material="metal"/>
      <geom name="pole_foot" type="cylinder" fromto="0 0 0 0 0 0.02" size="0.09" material="metal"/>
      <geom name="bracket_train_pole_1" type="box" pos="-0.04 0 0.190" size="0.04 0.03 0.01" material="metal"/>
      <geom name="block_train_pole_1" type="box" pos="-0.055 0 0.220" size="0.02 0.02 0.02" material="train"/>
      <geom name="bracket_test_pole" type="box" pos="-0.04 0 0.310" size="0.04 0.03 0.01" material="metal"/>
      <geom name="block_test_pole" type="box" pos="-0.055 0 0.340" size="0.02 0.02 0.02" material="test"/>
      <geom name="bracket_train_pole_2" type="box" pos="-0.04 0 0.430" size="0.04 0.03 0.01" material="metal"/>
      <geom name="block_train_pole_2" type="box" pos="-0.055 0 0.460" size="0.02 0.02 0.02" material="train"/>
    </body>

    <geom name="block_train_table_1" class="obstacle" type="box" pos="0.6 -0.12 0.32" size="0.02 0.02 0.02" material="train"/>
    <geom name="block_train_table_2" class="obstacle" type="box" pos="0.58 0.14 0.32" size="0.02 0.02 0.02" material="train"/>
    <geom name="block_train_table_3" class="obstacle" type="box" pos="0.68 -0.04 0.32" size="0.02 0.02 0.02" material="train"/>
    <geom name="block_test_table_1" class="obstacle" type="box" pos="0.64 -0.03 0.32" size="0.02 0.02 0.02" material="test"/>
    <geom name="block_test_table_2" class="obstacle" type="box" pos="0.65 0.06 0.32" size="0.02 0.02 0.02" material="test"/>
    <geom name="block_test_far" class="obstacle" type="box" pos="0.56 -0.42 0.32" size="0.02 0.02 0.02" material="test"/>

    <!-- Table blocks are reached from above: tool axis down, tool x axis towards the robot. -->
    <site name="goal:train_table_1" class="goal" pos="0.6 -0.12 0.39" xyaxes="-1 0 0 0 1 0"/>
    <site name="goal:train_table_2" class="goal" pos="0.58 0.14 0.39" xyaxes="-1 0 0 0 1 0"/>
    <site name="goal:train_table_3" class="goal" pos="0.68 -0.04 0.39" xyaxes="-1 0 0 0 1 0"/>
    <site name="goal:test_table_1" class="goal" pos="0.64 -0.03 0.39" xyaxes="-1 0 0 0 1 0"/>
    <site name="goal:test_table_2" class="goal" pos="0.65 0.06 0.39" xyaxes="-1 0 0 0 1 0"/>
    <site name="goal:test_far" class="goal" pos="0.56 -0.42 0.39" xyaxes="-1 0 0 0 1 0"/>
    <!-- Pole blocks are reached horizontally from the robot side: tool axis pointing away from the base. -->
    <site name="goal:train_pole_1" class="goal" pos="0.6213 0.4833 0.220" xyaxes="0 0 -1 -0.6139 0.7894 0"/>
    <site name="goal:test_pole" class="goal" pos="0.6213 0.4833 0.340" xyaxes="0 0 -1 -0.6139 0.7894 0"/>
    <site name="goal:train_pole_2" class="goal" pos="0.6213 0.4833 0.460" xyaxes="0 0 -1 -0.6139 0.7894 0"/>
  </worldbody>

  <keyframe>
    <!-- The hand 8 cm behind the table's back edge and 8 cm below its top, pointing down. -->
    <key name="start" qpos="0 0.5009 0 1.8831 0 0.7578 0" ctrl="0 0.5009 0 1.8831 0 0.7578 0"/>
  </keyframe>
</mujoco>
