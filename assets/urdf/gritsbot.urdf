<?xml version="1.0"?>
<!--
  GRITSbot (Robotarium) for PyBullet.

  Frame of base_link: origin at the midpoint of the wheel axle, x forward, z up; it sits 0.016 m
  (the wheel radius) above the ground. The pose point of the testbed is this origin projected
  on the ground. PyBullet reports a base at its centre of mass; the backend converts.

  The centre of mass sits 12 mm below the axle (4 mm above the ground), so the body hangs level
  between its wheels like a pendulum and the casters, 3 mm clear of the ground, only catch hard
  pitching. A caster that carries load all the time biases PyBullet's iterative solver (the
  robot creeps against its wheels); this layout tracks the ideal unicycle to a fraction of a
  percent with few solver iterations.

  Collision:
    body    upright cylinder, diameter 0.11 m (the testbed's robot diameter), raised 0.014 m
            off the ground, so robot-robot contact happens at 0.11 m between centres
    casters two frictionless spheres fixed under the body, front and back (part of base_link),
            3 mm above the ground when the body is level
    wheels  spheres of radius 0.016 m whose ground contacts are 0.105 m apart (BASE_LENGTH);
            their inertia stands for the motor and gearbox seen at the wheel, which also keeps
            the wheel-to-body mass ratio kind to the solver
  Friction and collision filtering (wheels touch only the ground) are also set by the backend,
  and so is a damping torque on the body's pitch and roll rates that stands for the casters'
  resistance (without it the hanging body rocks on its wheels for seconds after a stop).
-->
<robot name="gritsbot">
  <material name="body_grey">
    <color rgba="0.25 0.25 0.28 1.0"/>
  </material>
  <material name="wheel_black">
    <color rgba="0.05 0.05 0.05 1.0"/>
  </material>
  <material name="marker_white">
    <color rgba="0.95 0.95 0.95 1.0"/>
  </material>

  <link name="base_link">
    <contact>
      <lateral_friction value="0.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 -0.012" rpy="0 0 0"/>
      <mass value="0.22"/>
      <!-- solid cylinder r = 0.055 m, h = 0.07 m -->
      <inertia ixx="2.56e-4" ixy="0" ixz="0" iyy="2.56e-4" iyz="0" izz="3.33e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0315" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.065"/>
      </geometry>
      <material name="body_grey"/>
    </visual>
    <visual>
      <!-- heading marker on the top face -->
      <origin xyz="0.03 0 0.0645" rpy="0 0 0"/>
      <geometry>
        <box size="0.03 0.012 0.002"/>
      </geometry>
      <material name="marker_white"/>
    </visual>
    <collision>
      <!-- spans 0.014 m to 0.079 m above the ground -->
      <origin xyz="0 0 0.0315" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.065"/>
      </geometry>
    </collision>
    <collision>
      <!-- front caster -->
      <origin xyz="0.04 0 -0.008" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
    </collision>
    <collision>
      <!-- back caster -->
      <origin xyz="-0.04 0 -0.008" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
    </collision>
  </link>

  <link name="left_wheel">
    <contact>
      <lateral_friction value="1.2"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="3e-5" ixy="0" ixz="0" iyy="3e-5" iyz="0" izz="3e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.016" length="0.006"/>
      </geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.016"/>
      </geometry>
    </collision>
  </link>

  <link name="right_wheel">
    <contact>
      <lateral_friction value="1.2"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="3e-5" ixy="0" ixz="0" iyy="3e-5" iyz="0" izz="3e-5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.016" length="0.006"/>
      </geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.016"/>
      </geometry>
    </collision>
  </link>

  <!-- Joint order matters to the backend: index 0 is the left wheel, index 1 the right. -->
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.0525 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.05" velocity="20.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.0525 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.05" velocity="20.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
</robot>
