<!--
  The Panda hand alone, floating, for grasp trials. Generated from mjcf/panda.xml's hand subtree
  (same bodies, geoms, finger joints, tendon and finger actuator; a test keeps them identical).

  The hand is a free body welded to the mocap body `hand_target`: a trial moves the target and
  the stiff weld drags the hand along (the hand's own actual path is what a trial records).
  Gravity is off by default, as in the shaking trials; a scene may switch it back on.
-->
<mujoco model="panda_hand">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10" noslip_iterations="0" gravity="0 0 0"/>

  <default>
    <default class="panda">
      <joint armature="0.1" damping="1" axis="0 0 1"/>
      <geom contype="1" conaffinity="2" group="3" condim="3" friction="0.8 0.005 0.0001"
            solref="0.004 1" rgba="0.9 0.9 0.92 1"/>
      <default class="finger">
        <!-- damping 350 N s/m: 70 N moves a free finger at the Panda hand's 0.2 m/s. -->
        <joint type="slide" axis="0 1 0" range="0 0.04" armature="0.2" damping="350"/>
        <geom rgba="0.25 0.25 0.27 1"/>
        <default class="pad">
          <!-- Rubber pads: friction 1.0 (docs/protocol.md), torsional friction so a held object
               does not spin about the closing axis too freely. solref 0.01 with a hard
               solimp: a stiffer reference (0.002) made the squeezed contact chatter and a
               held 0.2 kg box creep 2.5 mm/s; at 0.01 it settles within 0.7 mm and stays. -->
          <geom condim="4" friction="1.0 0.01 0.0001" solref="0.01 1" solimp="0.99 0.999 0.001"
                priority="1" rgba="0.1 0.1 0.1 1"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="hand_target" mocap="true" pos="0 0 0.5"/>
    <body name="hand" pos="0 0 0.5" childclass="panda">
      <freejoint name="hand_free"/>
      <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
      <geom name="hand_body" type="box" pos="0 -0.002 0.016" size="0.0316 0.102 0.042"/>
      <site name="tcp" pos="0 0 0.1034" size="0.005" rgba="1 0 0 1"/>

      <!-- The pad's inner face lies on its finger's y = 0 plane, which slides to
           hand y = +-opening: the jaw closes from 0.08 m to 0. -->
      <body name="left_finger" pos="0 0 0.0584">
        <inertial pos="0 0.012 0.03" mass="0.015" diaginertia="2.375e-6 2.375e-6 7.5e-7"/>
        <joint name="finger_joint1" class="finger"/>
        <geom name="left_finger_body" class="finger" type="box" pos="0 0.016 0.027" size="0.0105 0.008 0.027"/>
        <geom name="left_pad" class="pad" type="box" pos="0 0.0076 0.04475" size="0.00875 0.0076 0.00925"/>
      </body>
      <body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1">
        <inertial pos="0 0.012 0.03" mass="0.015" diaginertia="2.375e-6 2.375e-6 7.5e-7"/>
        <joint name="finger_joint2" class="finger"/>
        <geom name="right_finger_body" class="finger" type="box" pos="0 0.016 0.027" size="0.0105 0.008 0.027"/>
        <geom name="right_pad" class="pad" type="box" pos="0 0.0076 0.04475" size="0.00875 0.0076 0.00925"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- Length = the mean finger opening, 0 (closed) to 0.04 m (open). -->
    <fixed name="fingers_split">
      <joint joint="finger_joint1" coef="0.5"/>
      <joint joint="finger_joint2" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="fingers_coupled" joint1="finger_joint1" joint2="finger_joint2" solref="0.005 1" solimp="0.95 0.99 0.001"/>
    <weld name="hand_drive" body1="hand_target" body2="hand" solref="0.002 1" solimp="0.99 0.999 0.001"/>
  </equality>

  <actuator>
    <!-- ctrl = commanded opening of each finger (m). The tendon force 140 N gives each finger
         70 N against the object: the Panda hand's continuous grasp force. kp saturates that
         force once a finger is 7 mm short of its target, so any grasp squeezes with 70 N. -->
    <general name="fingers" tendon="fingers_split" ctrlrange="0 0.04" forcerange="-140 140" biastype="affine"
             gainprm="20000" biasprm="0 -20000 -400"/>
  </actuator>
</mujoco>
