<!--
  Franka Emika Panda: the 7-joint arm and the Panda hand, written for ngdf-rs from the numbers in
  docs/protocol.md (joint origins, limits, hand and finger geometry; the robot base at the world origin).

  Kinematics: each body's pos/quat is the joint origin of docs/protocol.md; every joint turns about its
  body's z. Quaternions are w-first; q(rx, a) = (cos a/2, sin a/2, 0, 0) for the +-pi/2 turns.
  urdf/panda.urdf holds the same kinematics; tests/suite prove they agree with MuJoCo to 1e-9.

  Collision geometry: capsules and boxes around each link (group 3), so contacts stay cheap and
  smooth. The robot does not collide with itself (contype 1, conaffinity 2): objects and the
  world use contype 2 / conaffinity 1 to touch it.

  Dynamics: published Panda link masses with diagonal inertias about plausible centres of mass;
  gravcomp="1" on every body, as the Panda's own controller compensates gravity; position
  servos on the arm with the Panda's torque limits; one actuator drives both fingers through a
  tendon, with an equality keeping them coupled (as the real hand's mechanism does).

  No keyframe: scenes add objects (and so qpos entries) to this model; the home configuration
  is ngdf::robot::HOME_Q, set by ngdf::sim::panda::PandaHandles.
-->
<mujoco model="panda">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10" noslip_iterations="3"/>

  <default>
    <default class="panda">
      <joint armature="0.1" damping="1" axis="0 0 1"/>
      <geom contype="1" conaffinity="2" group="3" condim="3" friction="0.8 0.005 0.0001"
            solref="0.004 1" rgba="0.9 0.9 0.92 1"/>
      <default class="shoulder">
        <position kp="4500" kv="450" forcerange="-87 87"/>
      </default>
      <default class="elbow">
        <position kp="3500" kv="350" forcerange="-87 87"/>
      </default>
      <default class="wrist">
        <position kp="2000" kv="200" forcerange="-12 12"/>
      </default>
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
    <body name="link0" childclass="panda" gravcomp="1">
      <inertial pos="-0.041 0 0.05" mass="0.63" diaginertia="0.00315 0.00388 0.00428"/>
      <geom name="link0_base" type="box" pos="-0.04 0 0.03" size="0.11 0.09 0.03"/>
      <geom name="link0_body" type="capsule" fromto="0 0 0.06 0 0 0.2" size="0.075"/>

      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0.0039 0.0021 -0.1" mass="4.97" diaginertia="0.042 0.042 0.009"/>
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom name="link1_body" type="capsule" fromto="0 0 -0.2 0 0 -0.06" size="0.06"/>
        <geom name="link1_joint2" type="capsule" fromto="0 -0.06 0 0 0.06 0" size="0.06"/>

        <body name="link2" quat="0.7071067811865476 -0.7071067811865476 0 0" gravcomp="1">
          <inertial pos="-0.0031 -0.0287 0.0035" mass="0.65" diaginertia="0.00796 0.0281 0.026"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom name="link2_body" type="capsule" fromto="0 -0.06 0 0 -0.2 0" size="0.06"/>

          <body name="link3" pos="0 -0.316 0" quat="0.7071067811865476 0.7071067811865476 0 0" gravcomp="1">
            <inertial pos="0.0275 0.0393 -0.0665" mass="3.23" diaginertia="0.0372 0.0362 0.0108"/>
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom name="link3_body" type="capsule" fromto="0 0 -0.16 0 0 -0.05" size="0.06"/>
            <geom name="link3_joint4" type="capsule" fromto="0.0825 -0.02 0 0.0825 0.07 0" size="0.055"/>

            <body name="link4" pos="0.0825 0 0" quat="0.7071067811865476 0.7071067811865476 0 0" gravcomp="1">
              <inertial pos="-0.0532 0.1044 0.0275" mass="3.59" diaginertia="0.0259 0.0196 0.0283"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom name="link4_joint4" type="capsule" fromto="0 0 -0.04 0 0 0.05" size="0.055"/>
              <geom name="link4_body" type="capsule" fromto="-0.0825 0.04 0 -0.0825 0.13 0" size="0.055"/>

              <body name="link5" pos="-0.0825 0.384 0" quat="0.7071067811865476 -0.7071067811865476 0 0" gravcomp="1">
                <inertial pos="-0.012 0.041 -0.0384" mass="1.23" diaginertia="0.0355 0.0295 0.00863"/>
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom name="link5_body" type="capsule" fromto="0 0 -0.26 0 0 -0.17" size="0.06"/>
                <geom name="link5_forearm" type="capsule" fromto="0 0.07 -0.18 0 0.075 -0.03" size="0.035"/>

                <body name="link6" quat="0.7071067811865476 0.7071067811865476 0 0" gravcomp="1">
                  <inertial pos="0.0601 -0.0141 -0.0105" mass="1.67" diaginertia="0.00196 0.00435 0.00543"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom name="link6_joint6" type="capsule" fromto="0 0 -0.045 0 0 0.01" size="0.05"/>
                  <geom name="link6_body" type="capsule" fromto="0.02 0 0 0.088 0 0" size="0.045"/>

                  <body name="link7" pos="0.088 0 0" quat="0.7071067811865476 0.7071067811865476 0 0" gravcomp="1">
                    <inertial pos="0.0105 -0.0043 0.0616" mass="0.74" diaginertia="0.0125 0.01 0.00482"/>
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom name="link7_body" type="capsule" fromto="0 0 -0.03 0 0 0.09" size="0.045"/>

                    <!-- Flange 0.107 above link7, hand turned -45 deg about z: (cos -pi/8, 0, 0, sin -pi/8). -->
                    <body name="hand" pos="0 0 0.107" quat="0.9238795325112867 0 0 -0.3826834323650898" gravcomp="1">
                      <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                      <geom name="hand_body" type="box" pos="0 -0.002 0.016" size="0.0316 0.102 0.042"/>
                      <site name="tcp" pos="0 0 0.1034" size="0.005" rgba="1 0 0 1"/>

                      <!-- The pad's inner face lies on its finger's y = 0 plane, which slides to
                           hand y = +-opening: the jaw closes from 0.08 m to 0. -->
                      <body name="left_finger" pos="0 0 0.0584" gravcomp="1">
                        <inertial pos="0 0.012 0.03" mass="0.015" diaginertia="2.375e-6 2.375e-6 7.5e-7"/>
                        <joint name="finger_joint1" class="finger"/>
                        <geom name="left_finger_body" class="finger" type="box" pos="0 0.016 0.027" size="0.0105 0.008 0.027"/>
                        <geom name="left_pad" class="pad" type="box" pos="0 0.0076 0.04475" size="0.00875 0.0076 0.00925"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" quat="0 0 0 1" gravcomp="1">
                        <inertial pos="0 0.012 0.03" mass="0.015" diaginertia="2.375e-6 2.375e-6 7.5e-7"/>
                        <joint name="finger_joint2" class="finger"/>
                        <geom name="right_finger_body" class="finger" type="box" pos="0 0.016 0.027" size="0.0105 0.008 0.027"/>
                        <geom name="right_pad" class="pad" type="box" pos="0 0.0076 0.04475" size="0.00875 0.0076 0.00925"/>
                      </body>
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

  <tendon>
    <!-- Length = the mean finger opening, 0 (closed) to 0.04 m (open). -->
    <fixed name="fingers_split">
      <joint joint="finger_joint1" coef="0.5"/>
      <joint joint="finger_joint2" coef="0.5"/>
    </fixed>
  </tendon>

  <equality>
    <joint name="fingers_coupled" joint1="finger_joint1" joint2="finger_joint2" solref="0.005 1" solimp="0.95 0.99 0.001"/>
  </equality>

  <actuator>
    <position name="actuator1" class="shoulder" joint="joint1" ctrlrange="-2.8973 2.8973"/>
    <position name="actuator2" class="shoulder" joint="joint2" ctrlrange="-1.7628 1.7628"/>
    <position name="actuator3" class="elbow" joint="joint3" ctrlrange="-2.8973 2.8973"/>
    <position name="actuator4" class="elbow" joint="joint4" ctrlrange="-3.0718 -0.0698"/>
    <position name="actuator5" class="wrist" joint="joint5" ctrlrange="-2.8973 2.8973"/>
    <position name="actuator6" class="wrist" joint="joint6" ctrlrange="-0.0175 3.7525"/>
    <position name="actuator7" class="wrist" joint="joint7" ctrlrange="-2.8973 2.8973"/>
    <!-- ctrl = commanded opening of each finger (m). The tendon force 140 N gives each finger
         70 N against the object: the Panda hand's continuous grasp force. kp saturates that
         force once a finger is 7 mm short of its target, so any grasp squeezes with 70 N. -->
    <general name="fingers" tendon="fingers_split" ctrlrange="0 0.04" forcerange="-140 140" biastype="affine"
             gainprm="20000" biasprm="0 -20000 -400"/>
  </actuator>
</mujoco>
