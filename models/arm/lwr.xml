<!-- Generated from models/src/arm.rs by the generate-models binary of gpdmp-models; do not edit. -->
<mujoco model="lwr">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <default>
    <default class="lwr">
      <joint type="hinge" actuatorgravcomp="true"/>
      <geom contype="2" conaffinity="0" condim="3" group="2"/>
      <site group="3"/>
    </default>
  </default>
  <asset>
    <material name="lwr_light" rgba="0.86 0.87 0.88 1" specular="0.4" shininess="0.5"/>
    <material name="lwr_orange" rgba="0.95 0.47 0.13 1" specular="0.4" shininess="0.5"/>
    <material name="lwr_dark" rgba="0.22 0.23 0.25 1" specular="0.4" shininess="0.5"/>
  </asset>
  <worldbody>
    <body name="base" childclass="lwr">
      <inertial pos="0 0 0.055" mass="4" diaginertia="0.009658333333333333 0.009658333333333333 0.01125"/>
      <geom name="base_shell" type="cylinder" fromto="0 0 0 0 0 0.11" size="0.075" material="lwr_light"/>
      <body name="link_1" pos="0 0 0.11" gravcomp="1">
        <joint name="joint_1" axis="0 0 1" range="-2.9670597283903604 2.9670597283903604" armature="0.3" damping="0.5" actuatorfrcrange="-176 176"/>
        <inertial pos="0 0 0.10025" mass="2.7" diaginertia="0.011896931250000001 0.011896931250000001 0.0057037500000000005"/>
        <geom name="link_1_shell" type="capsule" fromto="0 0 0 0 0 0.2005" size="0.065" material="lwr_orange"/>
        <body name="link_2" pos="0 0 0.2005" gravcomp="1">
          <joint name="joint_2" axis="0 1 0" range="-2.0943951023931953 2.0943951023931953" armature="0.3" damping="0.5" actuatorfrcrange="-176 176"/>
          <inertial pos="0 0 0.1" mass="2.7" diaginertia="0.011851875000000003 0.011851875000000003 0.0057037500000000005"/>
          <geom name="link_2_shell" type="capsule" fromto="0 0 0 0 0 0.2" size="0.065" material="lwr_orange"/>
          <body name="link_3" pos="0 0 0.2" gravcomp="1">
            <joint name="joint_3" axis="0 0 1" range="-2.9670597283903604 2.9670597283903604" armature="0.2" damping="0.5" actuatorfrcrange="-100 100"/>
            <inertial pos="0 0 0.1" mass="2.7" diaginertia="0.011430000000000003 0.011430000000000003 0.00486"/>
            <geom name="link_3_shell" type="capsule" fromto="0 0 0 0 0 0.2" size="0.06" material="lwr_orange"/>
            <body name="link_4" pos="0 0 0.2" gravcomp="1">
              <joint name="joint_4" axis="0 1 0" range="-2.0943951023931953 2.0943951023931953" armature="0.2" damping="0.5" actuatorfrcrange="-100 100"/>
              <inertial pos="0 0 0.1" mass="2.7" diaginertia="0.011430000000000003 0.011430000000000003 0.00486"/>
              <geom name="link_4_shell" type="capsule" fromto="0 0 0 0 0 0.2" size="0.06" material="lwr_orange"/>
              <body name="link_5" pos="0 0 0.2" gravcomp="1">
                <joint name="joint_5" axis="0 0 1" range="-2.9670597283903604 2.9670597283903604" armature="0.1" damping="0.5" actuatorfrcrange="-100 100"/>
                <inertial pos="0 0 0.095" mass="1.7" diaginertia="0.006399791666666667 0.006399791666666667 0.00257125"/>
                <geom name="link_5_shell" type="capsule" fromto="0 0 0 0 0 0.19" size="0.055" material="lwr_orange"/>
                <body name="link_6" pos="0 0 0.19" gravcomp="1">
                  <joint name="joint_6" axis="0 1 0" range="-2.0943951023931953 2.0943951023931953" armature="0.05" damping="0.5" actuatorfrcrange="-38 38"/>
                  <inertial pos="0 0 0.039" mass="1.6" diaginertia="0.0018112000000000004 0.0018112000000000004 0.0020000000000000005"/>
                  <geom name="link_6_shell" type="capsule" fromto="0 0 0 0 0 0.078" size="0.05" material="lwr_orange"/>
                  <body name="link_7" pos="0 0 0.078" gravcomp="1">
                    <joint name="joint_7" axis="0 0 1" range="-2.9670597283903604 2.9670597283903604" armature="0.05" damping="0.5" actuatorfrcrange="-38 38"/>
                    <inertial pos="0 0 -0.0075" mass="0.3" diaginertia="0.0001575 0.0001575 0.00030375"/>
                    <geom name="link_7_shell" type="cylinder" fromto="0 0 -0.015 0 0 0" size="0.045" material="lwr_light"/>
                    <body name="tool" pos="0 0 0.08" gravcomp="1">
                      <inertial pos="0 0 -0.04" mass="0.2" diaginertia="0.00012666666666666666 0.00012666666666666666 0.00004"/>
                      <geom name="tool_shell" type="capsule" fromto="0 0 -0.08 0 0 0" size="0.02" material="lwr_dark"/>
                      <site name="hand" pos="0 0 0" size="0.012" rgba="0.1 0.8 0.2 1"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="servo_1" class="lwr" joint="joint_1" kp="81000" kv="1080" ctrlrange="-2.9670597283903604 2.9670597283903604"/>
    <position name="servo_2" class="lwr" joint="joint_2" kp="81000" kv="1080" ctrlrange="-2.0943951023931953 2.0943951023931953"/>
    <position name="servo_3" class="lwr" joint="joint_3" kp="18225.000000000004" kv="243.00000000000003" ctrlrange="-2.9670597283903604 2.9670597283903604"/>
    <position name="servo_4" class="lwr" joint="joint_4" kp="18000" kv="240" ctrlrange="-2.0943951023931953 2.0943951023931953"/>
    <position name="servo_5" class="lwr" joint="joint_5" kp="2475" kv="33" ctrlrange="-2.9670597283903604 2.9670597283903604"/>
    <position name="servo_6" class="lwr" joint="joint_6" kp="1327.5" kv="17.7" ctrlrange="-2.0943951023931953 2.0943951023931953"/>
    <position name="servo_7" class="lwr" joint="joint_7" kp="1125" kv="15" ctrlrange="-2.9670597283903604 2.9670597283903604"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0.6 0 1.3 0 1.2415926535897932 0" ctrl="0 0.6 0 1.3 0 1.2415926535897932 0"/>
  </keyframe>
</mujoco>
