<!-- Assembly scenario (Sec. 4.1, Fig. 3 of the paper): a shelf with the upper and lower
     plates of a product and a toolbox with five tools and three screws, 10 objects in all.
     Each object has a goal site `goal:<name>` with the hand's position and orientation
     when reaching it: plates from the front (tool axis +y, into the shelf), tools and screws
     from above (tool axis down, turned with the object), 5 cm from the object.
     Obstacles: contype=1 conaffinity=2, so the arm (contype=2) collides with them.
     Angles are in radians: the included arm's compiler sets angle="radian". -->
<mujoco model="assembly">
  <include file="../arm/lwr.xml"/>

  <statistic center="0.4 0 0.3" extent="1.0"/>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.8" rgb2="0.95 0.95 0.97" width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.78 0.78 0.76" rgb2="0.68 0.68 0.66" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8" reflectance="0"/>
    <material name="shelf" rgba="0.75 0.72 0.66 1"/>
    <material name="toolbox" rgba="0.15 0.35 0.7 1"/>
    <material name="plate" rgba="0.7 0.72 0.75 1" specular="0.6"/>
    <material name="tool" rgba="0.2 0.2 0.22 1" specular="0.5"/>
    <material name="grip" rgba="0.85 0.2 0.15 1"/>
    <material name="screw" rgba="0.8 0.75 0.4 1" specular="0.8"/>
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
    <camera name="overview" pos="1.900 -0.900 1.300" xyaxes="0.527 0.850 -0.000 -0.445 0.276 0.852" fovy="45"/>

    <!-- Shelf on the robot's left, open towards the robot (-y). Boards' tops at z 0.14 and 0.40. -->
    <body name="shelf" pos="0.50 0.60 0" childclass="obstacle">
      <geom name="shelf_side_near" type="box" pos="-0.19 0 0.31" size="0.01 0.12 0.31" material="shelf"/>
      <geom name="shelf_side_far" type="box" pos="0.19 0 0.31" size="0.01 0.12 0.31" material="shelf"/>
      <geom name="shelf_back" type="box" pos="0 0.115 0.31" size="0.18 0.005 0.31" material="shelf"/>
      <geom name="shelf_board_lower" type="box" pos="0 0 0.13" size="0.18 0.12 0.01" material="shelf"/>
      <geom name="shelf_board_upper" type="box" pos="0 0 0.39" size="0.18 0.12 0.01" material="shelf"/>
      <geom name="shelf_top" type="box" pos="0 0 0.61" size="0.18 0.12 0.01" material="shelf"/>
      <geom name="lower_plate" type="box" pos="0 0.0 0.145" size="0.10 0.08 0.005" material="plate"/>
      <geom name="upper_plate" type="box" pos="0 0.0 0.405" size="0.10 0.08 0.005" material="plate"/>
    </body>

    <!-- Toolbox on the robot's right: floor top at z 0.10, rim at z 0.24. -->
    <body name="toolbox" pos="0.46 -0.33 0" childclass="obstacle">
      <geom name="toolbox_floor" type="box" pos="0 0 0.05" size="0.19 0.17 0.05" material="toolbox"/>
      <geom name="toolbox_wall_near" type="box" pos="-0.185 0 0.17" size="0.005 0.17 0.07" material="toolbox"/>
      <geom name="toolbox_wall_far" type="box" pos="0.185 0 0.17" size="0.005 0.17 0.07" material="toolbox"/>
      <geom name="toolbox_wall_left" type="box" pos="0 0.165 0.17" size="0.19 0.005 0.07" material="toolbox"/>
      <geom name="toolbox_wall_right" type="box" pos="0 -0.165 0.17" size="0.19 0.005 0.07" material="toolbox"/>
      <geom name="screw_holder" type="box" pos="0 -0.12 0.13" size="0.16 0.03 0.03" material="toolbox"/>
    </body>
    <geom name="ratchet" class="obstacle" type="box" pos="0.37 -0.23 0.112" size="0.06 0.015 0.012" euler="0 0 0.0000" material="tool"/>
    <geom name="hex_keys" class="obstacle" type="box" pos="0.45 -0.23 0.110" size="0.035 0.025 0.01" euler="0 0 0.0000" material="tool"/>
    <geom name="wrench" class="obstacle" type="box" pos="0.55 -0.25 0.106" size="0.065 0.012 0.006" euler="0 0 0.4363" material="tool"/>
    <geom name="screwdriver" class="obstacle" type="box" pos="0.36 -0.34 0.111" size="0.07 0.011 0.011" euler="0 0 1.5708" material="tool"/>
    <geom name="pliers" class="obstacle" type="box" pos="0.53 -0.35 0.108" size="0.06 0.02 0.008" euler="0 0 -0.5236" material="tool"/>
    <geom name="screw_left" class="obstacle" type="cylinder" pos="0.33 -0.45 0.185" size="0.007 0.025" material="screw"/>
    <geom name="screw_middle" class="obstacle" type="cylinder" pos="0.43 -0.45 0.185" size="0.007 0.025" material="screw"/>
    <geom name="screw_right" class="obstacle" type="cylinder" pos="0.53 -0.45 0.185" size="0.007 0.025" material="screw"/>

    <site name="goal:upper_plate" class="goal" pos="0.50 0.52 0.47" xyaxes="-1 0 0 0 0 1"/>
    <site name="goal:lower_plate" class="goal" pos="0.50 0.52 0.21" xyaxes="-1 0 0 0 0 1"/>
    <site name="goal:ratchet" class="goal" pos="0.37 -0.23 0.174" xyaxes="-1.0000 -0.0000 0 -0.0000 1.0000 0"/>
    <site name="goal:hex_keys" class="goal" pos="0.45 -0.23 0.170" xyaxes="-1.0000 -0.0000 0 -0.0000 1.0000 0"/>
    <site name="goal:wrench" class="goal" pos="0.55 -0.25 0.162" xyaxes="-0.9063 -0.4226 0 -0.4226 0.9063 0"/>
    <site name="goal:screwdriver" class="goal" pos="0.36 -0.34 0.172" xyaxes="-0.0000 -1.0000 0 -1.0000 0.0000 0"/>
    <site name="goal:pliers" class="goal" pos="0.53 -0.35 0.166" xyaxes="-0.8660 0.5000 0 0.5000 0.8660 0"/>
    <site name="goal:screw_left" class="goal" pos="0.33 -0.45 0.260" xyaxes="-1.0000 -0.0000 0 -0.0000 1.0000 0"/>
    <site name="goal:screw_middle" class="goal" pos="0.43 -0.45 0.260" xyaxes="-1.0000 -0.0000 0 -0.0000 1.0000 0"/>
    <site name="goal:screw_right" class="goal" pos="0.53 -0.45 0.260" xyaxes="-1.0000 -0.0000 0 -0.0000 1.0000 0"/>
  </worldbody>
</mujoco>
