<mujoco model="iiwa14">
  <!--
    KUKA LBR iiwa 14 R820: kinematics (link offsets), joint position, velocity and torque limits from
    KUKA's published LBR iiwa 7 R800 / 14 R820 specification (data sheet). Link masses, centres of mass and principal inertias follow the public robot
    descriptions of the iiwa (iiwa_stack's iiwa_description and Drake's manipulation models), rounded, re-expressed in link frames
    that are aligned with the base frame at q = 0. Armature (reflected rotor inertia) and joint
    damping are chosen for a stable 1 kHz torque loop; they are model values, not datasheet ones.
    All collision geometry is made of primitives; together they cover each link's volume, and links
    clear each other over the whole legal joint range except where the real arm folds into its base. Units: metres, kilograms, radians, seconds.
    Joint velocity limits (rad/s) are stored in the custom numeric "velocity_limits" because
    MJCF has no joint velocity-limit attribute; torque limits are the motor ctrlrange.
  -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <custom>
    <numeric name="velocity_limits" data="1.48353 1.48353 1.74533 1.309 2.26893 2.35619 2.35619"/>
  </custom>
  <default>
    <default class="iiwa14">
      <geom type="capsule" rgba="0.93 0.52 0.13 1" contype="1" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"/>
      <joint type="hinge" limited="true"/>
    </default>
  </default>
  <worldbody>
    <body name="link0" childclass="iiwa14">
      <inertial pos="-0.03 0 0.07" mass="5" diaginertia="0.05 0.06 0.03"/>
      <geom name="link0_col" type="cylinder" size="0.09 0.07375" pos="0 0 0.07375" rgba="0.3 0.3 0.3 1"/>
      <body name="link1" pos="0 0 0.1575">
        <inertial pos="0 -0.03 0.12" mass="5.76" diaginertia="0.033 0.0333 0.0123"/>
        <joint name="joint1" axis="0 0 1" range="-2.96706 2.96706" armature="0.4" damping="0.5" actuatorfrcrange="-320 320"/>
        <geom name="link1_col" fromto="0 0 0.02 0 0 0.2025" size="0.07"/>
        <body name="link2" pos="0 0 0.2025">
          <inertial pos="0.0003 0.059 0.042" mass="6.35" diaginertia="0.0305 0.0304 0.011"/>
          <joint name="joint2" axis="0 1 0" range="-2.0944 2.0944" armature="0.4" damping="0.5" actuatorfrcrange="-320 320"/>
          <geom name="link2_col" fromto="0 0 0 0 0 0.2045" size="0.07"/>
          <body name="link3" pos="0 0 0.2045">
            <inertial pos="0 0.03 0.13" mass="3.5" diaginertia="0.025 0.0238 0.0076"/>
            <joint name="joint3" axis="0 0 1" range="-2.96706 2.96706" armature="0.2" damping="0.4" actuatorfrcrange="-176 176"/>
            <geom name="link3_col" fromto="0 0 0 0 0 0.2155" size="0.065"/>
            <body name="link4" pos="0 0 0.2155">
              <inertial pos="0 0.067 0.034" mass="3.5" diaginertia="0.017 0.0164 0.006"/>
              <joint name="joint4" axis="0 -1 0" range="-2.0944 2.0944" armature="0.2" damping="0.4" actuatorfrcrange="-176 176"/>
              <geom name="link4_col" fromto="0 0 0 0 0 0.1845" size="0.065"/>
              <body name="link5" pos="0 0 0.1845">
                <inertial pos="0.0001 0.021 0.076" mass="3.5" diaginertia="0.01 0.0087 0.00449"/>
                <joint name="joint5" axis="0 0 1" range="-2.96706 2.96706" armature="0.1" damping="0.2" actuatorfrcrange="-110 110"/>
                <geom name="link5_col" fromto="0 0 0 0 0 0.2155" size="0.06"/>
                <body name="link6" pos="0 0 0.2155">
                  <inertial pos="0 0.0006 0.0004" mass="1.8" diaginertia="0.0049 0.0047 0.0036"/>
                  <joint name="joint6" axis="0 1 0" range="-2.0944 2.0944" armature="0.05" damping="0.1" actuatorfrcrange="-40 40"/>
                  <geom name="link6_col" fromto="0 0 0 0 0 0.081" size="0.055"/>
                  <body name="link7" pos="0 0 0.081">
                    <inertial pos="0 0 0.02" mass="1.2" diaginertia="0.001 0.001 0.001"/>
                    <joint name="joint7" axis="0 0 1" range="-3.05433 3.05433" armature="0.05" damping="0.1" actuatorfrcrange="-40 40"/>
                    <!-- link 7 (the flange disc, radius 0.045, 0 to 0.045 above joint 7): its first 30 mm lie inside
                         link6_col (every such point is within 0.055 m of link 6's end point), so link7_col
                         covers only the rest; their union is the whole disc, and link7_col clears link5_col
                         over joint 6's full range (tests/hybrid_env/test_self_collision.py) -->
                    <geom name="link7_col" type="cylinder" size="0.045 0.0075" pos="0 0 0.0375" rgba="0.3 0.3 0.3 1"/>
                    <site name="flange" pos="0 0 0.045" size="0.01" rgba="0 0 1 1"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="link0" body2="link1"/>
  </contact>
  <actuator>
    <motor name="motor1" joint="joint1" gear="1" ctrlrange="-320 320"/>
    <motor name="motor2" joint="joint2" gear="1" ctrlrange="-320 320"/>
    <motor name="motor3" joint="joint3" gear="1" ctrlrange="-176 176"/>
    <motor name="motor4" joint="joint4" gear="1" ctrlrange="-176 176"/>
    <motor name="motor5" joint="joint5" gear="1" ctrlrange="-110 110"/>
    <motor name="motor6" joint="joint6" gear="1" ctrlrange="-40 40"/>
    <motor name="motor7" joint="joint7" gear="1" ctrlrange="-40 40"/>
  </actuator>
</mujoco>
