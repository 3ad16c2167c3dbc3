<?xml version="1.0"?>
<!-- Generated from mjcf/panda.xml by `ngdf robot` with its export-urdf option: do not edit; edit the MJCF and regenerate. -->
<robot name="panda">
  <link name="link0">
    <inertial>
      <origin xyz="-0.041 0 0.05" rpy="0 0 0"/>
      <mass value="0.63"/>
      <inertia ixx="0.00315" ixy="0" ixz="0" iyy="0.00388" iyz="0" izz="0.00428"/>
    </inertial>
    <visual>
      <origin xyz="-0.04 0 0.03" rpy="0 0 0"/>
      <geometry>
        <box size="0.22 0.18 0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0.13" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.075" length="0.14"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0.2" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.075"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0.06" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.075"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="-0.04 0 0.03" rpy="0 0 0"/>
      <geometry>
        <box size="0.22 0.18 0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.13" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.075" length="0.14"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.2" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.075"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.06" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.075"/>
      </geometry>
    </collision>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.0039 0.0021 -0.1" rpy="0 0 0"/>
      <mass value="4.97"/>
      <inertia ixx="0.042" ixy="0" ixz="0" iyy="0.042" iyz="0" izz="0.009"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.13" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.14"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.06" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.2" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.12"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0.06 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 -0.06 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.13" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.14"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.06" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.2" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.12"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.06 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.06 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="-0.0031 -0.0287 0.0035" rpy="0 0 0"/>
      <mass value="0.65"/>
      <inertia ixx="0.00796" ixy="0" ixz="0" iyy="0.0281" iyz="0" izz="0.026"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.13 0" rpy="-1.5707963267948963 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.14"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 -0.2 0" rpy="-1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 -0.06 0" rpy="-1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 -0.13 0" rpy="-1.5707963267948963 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.14"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.2 0" rpy="-1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.06 0" rpy="-1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.0275 0.0393 -0.0665" rpy="0 0 0"/>
      <mass value="3.23"/>
      <inertia ixx="0.0372" ixy="0" ixz="0" iyy="0.0362" iyz="0" izz="0.0108"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.10500000000000001" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.11"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.05000000000000001" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.16" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0825 0.025 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.09000000000000001"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0825 0.07 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.0825 -0.019999999999999997 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.10500000000000001" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.11"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.05000000000000001" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.16" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.0825 0.025 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.09000000000000001"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.0825 0.07 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.0825 -0.019999999999999997 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </collision>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="-0.0532 0.1044 0.0275" rpy="0 0 0"/>
      <mass value="3.59"/>
      <inertia ixx="0.0259" ixy="0" ixz="0" iyy="0.0196" iyz="0" izz="0.0283"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005000000000000001" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.09"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0.05" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.039999999999999994" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="-0.0825 0.085 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.09"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="-0.0825 0.13 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="-0.0825 0.04000000000000001 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.005000000000000001" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.09"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.05" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.039999999999999994" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0825 0.085 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.09"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0825 0.13 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="-0.0825 0.04000000000000001 0" rpy="1.5707963267948963 0 0"/>
      <geometry>
        <sphere radius="0.055"/>
      </geometry>
    </collision>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="-0.012 0.041 -0.0384" rpy="0 0 0"/>
      <mass value="1.23"/>
      <inertia ixx="0.0355" ixy="0" ixz="0" iyy="0.0295" iyz="0" izz="0.00863"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.21500000000000002" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.09"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.17000000000000004" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.26" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0.07250000000000001 -0.105" rpy="3.108271657711546 0 0"/>
      <geometry>
        <cylinder radius="0.035" length="0.15008331019803633"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0.07500000000000002 -0.029999999999999985" rpy="3.108271657711546 0 0"/>
      <geometry>
        <sphere radius="0.035"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0.06999999999999999 -0.18" rpy="3.108271657711546 0 0"/>
      <geometry>
        <sphere radius="0.035"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.21500000000000002" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.09"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.17000000000000004" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.26" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.06"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.07250000000000001 -0.105" rpy="3.108271657711546 0 0"/>
      <geometry>
        <cylinder radius="0.035" length="0.15008331019803633"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.07500000000000002 -0.029999999999999985" rpy="3.108271657711546 0 0"/>
      <geometry>
        <sphere radius="0.035"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.06999999999999999 -0.18" rpy="3.108271657711546 0 0"/>
      <geometry>
        <sphere radius="0.035"/>
      </geometry>
    </collision>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0.0601 -0.0141 -0.0105" rpy="0 0 0"/>
      <mass value="1.67"/>
      <inertia ixx="0.00196" ixy="0" ixz="0" iyy="0.00435" iyz="0" izz="0.00543"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.017499999999999998" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.05" length="0.055"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0.010000000000000002" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.05"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.045" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.05"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.054 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.06799999999999999"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.088 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry>
        <sphere radius="0.045"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0.020000000000000004 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry>
        <sphere radius="0.045"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.017499999999999998" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.05" length="0.055"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.010000000000000002" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.05"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.045" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.05"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.054 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.06799999999999999"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.088 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry>
        <sphere radius="0.045"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.020000000000000004 0 0" rpy="0 -1.5707963267948966 0"/>
      <geometry>
        <sphere radius="0.045"/>
      </geometry>
    </collision>
  </link>
  <link name="link7">
    <inertial>
      <origin xyz="0.0105 -0.0043 0.0616" rpy="0 0 0"/>
      <mass value="0.74"/>
      <inertia ixx="0.0125" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.00482"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.12"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 0.09" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.045"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0 -0.03" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.045"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="3.141592653589793 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.12"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.09" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.045"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.03" rpy="3.141592653589793 0 0"/>
      <geometry>
        <sphere radius="0.045"/>
      </geometry>
    </collision>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="-0.01 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0017"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.002 0.016" rpy="0 0 0"/>
      <geometry>
        <box size="0.0632 0.204 0.084"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 -0.002 0.016" rpy="0 0 0"/>
      <geometry>
        <box size="0.0632 0.204 0.084"/>
      </geometry>
    </collision>
  </link>
  <link name="left_finger">
    <inertial>
      <origin xyz="0 0.012 0.03" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="0.000002375" ixy="0" ixz="0" iyy="0.000002375" iyz="0" izz="0.00000075"/>
    </inertial>
    <visual>
      <origin xyz="0 0.016 0.027" rpy="0 0 0"/>
      <geometry>
        <box size="0.021 0.016 0.054"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0.0076 0.04475" rpy="0 0 0"/>
      <geometry>
        <box size="0.0175 0.0152 0.0185"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0.016 0.027" rpy="0 0 0"/>
      <geometry>
        <box size="0.021 0.016 0.054"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.0076 0.04475" rpy="0 0 0"/>
      <geometry>
        <box size="0.0175 0.0152 0.0185"/>
      </geometry>
    </collision>
  </link>
  <link name="right_finger">
    <inertial>
      <origin xyz="0 0.012 0.03" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="0.000002375" ixy="0" ixz="0" iyy="0.000002375" iyz="0" izz="0.00000075"/>
    </inertial>
    <visual>
      <origin xyz="0 0.016 0.027" rpy="0 0 0"/>
      <geometry>
        <box size="0.021 0.016 0.054"/>
      </geometry>
    </visual>
    <visual>
      <origin xyz="0 0.0076 0.04475" rpy="0 0 0"/>
      <geometry>
        <box size="0.0175 0.0152 0.0185"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0.016 0.027" rpy="0 0 0"/>
      <geometry>
        <box size="0.021 0.016 0.054"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0 0.0076 0.04475" rpy="0 0 0"/>
      <geometry>
        <box size="0.0175 0.0152 0.0185"/>
      </geometry>
    </collision>
  </link>
  <link name="tcp">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <parent link="link0"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>
  <joint name="joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link2"/>
    <child link="link3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>
  <joint name="joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link3"/>
    <child link="link4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>
  <joint name="joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="link4"/>
    <child link="link5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <joint name="joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link5"/>
    <child link="link6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>
  <joint name="joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link6"/>
    <child link="link7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>
  <joint name="link7_to_hand" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 -0.7853981633974484"/>
    <parent link="link7"/>
    <child link="hand"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
  <joint name="finger_joint1" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <parent link="hand"/>
    <child link="left_finger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="70" velocity="0.2"/>
  </joint>
  <joint name="finger_joint2" type="prismatic">
    <origin xyz="0 0 0.0584" rpy="0 0 3.141592653589793"/>
    <parent link="hand"/>
    <child link="right_finger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="70" velocity="0.2"/>
    <mimic joint="finger_joint1"/>
  </joint>
  <joint name="hand_to_tcp" type="fixed">
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
    <parent link="hand"/>
    <child link="tcp"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/>
  </joint>
</robot>
