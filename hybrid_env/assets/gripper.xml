<mujoco model="gripper">
  <!--
    The three-finger block gripper of the published system (thesis, Appendix B), in primitives:
    a mount on the flange, a palm carrying a dovetail channel, two static fingers on one side and
    one movable finger that slides in the channel (the prismatic joint "finger"). An elastic band
    pulls the movable finger closed: modelled as the joint spring (stiffness 150 N/m towards a
    pre-stretched reference of -0.05 m, so a 0.10 m block is squeezed with about 22 N). The
    opening actuator "open" pulls against the band: ctrl in [0, 1] maps to 0..45 N, so ctrl = 1
    opens fully and ctrl = 0 lets the band close the finger; the finger's damping (150 N s/m)
    holds its closing speed to about 0.2 m/s, so the pads meet a block without a jolt that the
    arm's collision detection would take for a collision. Rubber pads on the inner faces have high
    friction and torsional friction (condim 4) and a contact of their own (priority 1: MuJoCo
    would otherwise mix their contact parameters with the block's): a 2 ms time constant and an
    impedance up to 0.99, so a held block creeps less than 1 mm in the hand through the fastest
    reach (soft contacts let a block under a steady tangential load creep at a rate that falls
    with the time constant and rises with 1 - impedance). A block is held by contact and friction
    alone.

    Frame: z along the flange axis (the approach direction), y the closing direction (the movable
    finger moves along +y when opening). The joint value is the pad-to-pad opening in metres.
    The TCP site lies between the pads, 0.11 m from the flange, 0.05 m in front of the static pads.
  -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <default class="gripper">
      <geom contype="1" conaffinity="1" condim="3" friction="0.6 0.005 0.0001" rgba="0.75 0.75 0.78 1"/>
      <default class="pad">
        <geom type="box" condim="4" friction="1.0 0.02 0.0002" priority="1" solref="0.002 1"
              solimp="0.8 0.99 0.002 0.5 2" rgba="0.15 0.15 0.15 1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="gripper" childclass="gripper">
      <inertial pos="0 -0.01 0.045" mass="0.9" diaginertia="0.0025 0.0012 0.002"/>
      <geom name="mount" type="cylinder" size="0.04 0.01" pos="0 0 0.01"/>
      <geom name="palm" type="box" size="0.04 0.085 0.015" pos="0 0 0.035"/>
      <geom name="static_finger_a" type="box" size="0.012 0.006 0.0375" pos="0.025 -0.062 0.0875"/>
      <geom name="static_finger_b" type="box" size="0.012 0.006 0.0375" pos="-0.025 -0.062 0.0875"/>
      <geom name="static_pad_a" class="pad" size="0.012 0.003 0.0225" pos="0.025 -0.053 0.1025"/>
      <geom name="static_pad_b" class="pad" size="0.012 0.003 0.0225" pos="-0.025 -0.053 0.1025"/>
      <site name="tcp" pos="0 0 0.11" size="0.006" rgba="1 0 0 1"/>
      <!-- the camera-calibration marker: a magenta disc on the palm's flange-side face near its
           end, clear of the flange, seen from above when the gripper points down; visual only,
           massless (the body's inertial is explicit) -->
      <geom name="marker" type="cylinder" size="0.011 0.001" pos="0 0.072 0.0195" contype="0"
            conaffinity="0" rgba="1 0 1 1"/>
      <body name="movable_finger">
        <inertial pos="0 -0.038 0.085" mass="0.08" diaginertia="6e-5 6e-5 2e-5"/>
        <joint name="finger" type="slide" axis="0 1 0" range="0.005 0.13" stiffness="150"
               springref="-0.05" damping="150" armature="0.01" solreflimit="0.004 1"/>
        <geom name="movable_finger" type="box" size="0.016 0.006 0.0375" pos="0 -0.038 0.0875"/>
        <geom name="movable_pad" class="pad" size="0.016 0.003 0.0225" pos="0 -0.047 0.1025"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="open" joint="finger" ctrlrange="0 1" gainprm="45" biastype="none"/>
  </actuator>
</mujoco>
