<!--
  UR5 arm for gddpg, authored from public parameters.

  Kinematics: the UR5 joint origins of the ROS-Industrial `ur_description`
  package (equivalent to the UR5 DH table: d1 = 0.089159, a2 = -0.425,
  a3 = -0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823 m).
  Masses: the same source (3.7, 8.393, 2.275, 1.219, 1.219, 0.1879 kg);
  inertias are those of solid cylinders along each link (radius 0.06 m for
  the shoulder, upper arm and forearm, 0.04 m for the wrists).
  Torque limits: UR5 datasheet, 150 N m (base, shoulder, elbow) and 28 N m
  (wrists); the motors take a normalized control in [-1, 1].
  Joint damping (not published): viscous, chosen so that a saturated motor
  settles near the UR5 joint speed limit of pi rad/s (48 and 9 N m s/rad).
  Armature 0.1 kg m^2 on the large joints (the value MuJoCo Menagerie uses
  for its UR5e) and 0.02 on the wrists.
  Gravity compensation: every body carries gravcomp="1" and the joints route
  it through the actuators (actuatorgravcomp), so compensation plus command
  never exceeds the joint torque limit (actuatorfrcrange).
  Collision: the arm does not collide; only the tool and the part it holds
  collide with the fixture (contype/conaffinity set by the task builder).

  The body `tool` is the sensing side of a Robotiq FT 300 style wrist sensor
  (75 mm diameter, 37.5 mm tall, 0.3 kg); the task builder mounts the held
  part on it, and the force/torque sensors on site `ft_site` then measure
  everything the tool and part feel, contact included.
-->
<mujoco model="ur5">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <default class="ur5">
      <geom type="capsule" contype="0" conaffinity="0" rgba="0.70 0.74 0.78 1" group="1"/>
      <joint axis="0 1 0" range="-6.2832 6.2832" armature="0.1" damping="48"/>
      <default class="wrist">
        <joint armature="0.02" damping="9"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="base" childclass="ur5" gravcomp="1">
      <inertial pos="0 0 0.025" mass="4.0" diaginertia="0.00443333 0.00443333 0.0072"/>
      <geom type="cylinder" size="0.075 0.045" pos="0 0 0.045" rgba="0.25 0.27 0.30 1"/>
      <body name="shoulder_link" pos="0 0 0.089159" gravcomp="1">
        <inertial pos="0 0 0" mass="3.7" diaginertia="0.0102675 0.0102675 0.00666"/>
        <joint name="shoulder_pan" axis="0 0 1" actuatorfrcrange="-150 150" actuatorgravcomp="true"/>
        <geom type="cylinder" size="0.06 0.075" pos="0 0.06 0" quat="0.7071068 0.7071068 0 0"/>
        <body name="upper_arm_link" pos="0 0.13585 0" quat="0.7071068 0 0.7071068 0" gravcomp="1">
          <inertial pos="0 0 0.2125" mass="8.393" diaginertia="0.133886 0.133886 0.0151074"/>
          <joint name="shoulder_lift" actuatorfrcrange="-150 150" actuatorgravcomp="true"/>
          <geom size="0.054" fromto="0 0 0 0 0 0.425"/>
          <body name="forearm_link" pos="0 -0.1197 0.425" gravcomp="1">
            <inertial pos="0 0 0.196125" mass="2.275" diaginertia="0.0312168 0.0312168 0.004095"/>
            <joint name="elbow" actuatorfrcrange="-150 150" actuatorgravcomp="true"/>
            <geom size="0.042" fromto="0 0 0 0 0 0.39225"/>
            <body name="wrist_1_link" pos="0 0 0.39225" quat="0.7071068 0 0.7071068 0" gravcomp="1">
              <inertial pos="0 0 0" mass="1.219" diaginertia="0.0019504 0.0019504 0.0009752"/>
              <joint name="wrist_1" class="wrist" actuatorfrcrange="-28 28" actuatorgravcomp="true"/>
              <geom size="0.038" fromto="0 -0.02 0 0 0.11 0"/>
              <body name="wrist_2_link" pos="0 0.093 0" gravcomp="1">
                <inertial pos="0 0 0" mass="1.219" diaginertia="0.0019504 0.0019504 0.0009752"/>
                <joint name="wrist_2" class="wrist" axis="0 0 1" actuatorfrcrange="-28 28" actuatorgravcomp="true"/>
                <geom size="0.038" fromto="0 0 -0.02 0 0 0.11"/>
                <body name="wrist_3_link" pos="0 0 0.09465" gravcomp="1">
                  <inertial pos="0 0 0" mass="0.1879" diaginertia="8.46959e-05 8.46959e-05 0.000132117"/>
                  <joint name="wrist_3" class="wrist" actuatorfrcrange="-28 28" actuatorgravcomp="true"/>
                  <geom type="cylinder" size="0.0375 0.035" pos="0 0.047 0" quat="0.7071068 0.7071068 0 0" rgba="0.25 0.27 0.30 1"/>
                  <!-- flange: z axis points out of the wrist, along wrist_3's y axis -->
                  <body name="flange" pos="0 0.0823 0" quat="0.7071068 -0.7071068 0 0" gravcomp="1">
                    <inertial pos="0 0 0.01875" mass="0.3" diaginertia="0.000141 0.000141 0.000211"/>
                    <geom type="cylinder" size="0.0375 0.01875" pos="0 0 0.01875" rgba="0.15 0.15 0.17 1"/>
                    <body name="tool" pos="0 0 0.0375" gravcomp="1">
                      <site name="ft_site" size="0.005" rgba="1 0.5 0 1"/>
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
    <motor name="shoulder_pan" joint="shoulder_pan" gear="150" ctrlrange="-1 1"/>
    <motor name="shoulder_lift" joint="shoulder_lift" gear="150" ctrlrange="-1 1"/>
    <motor name="elbow" joint="elbow" gear="150" ctrlrange="-1 1"/>
    <motor name="wrist_1" joint="wrist_1" gear="28" ctrlrange="-1 1"/>
    <motor name="wrist_2" joint="wrist_2" gear="28" ctrlrange="-1 1"/>
    <motor name="wrist_3" joint="wrist_3" gear="28" ctrlrange="-1 1"/>
  </actuator>
  <sensor>
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
  </sensor>
</mujoco>
