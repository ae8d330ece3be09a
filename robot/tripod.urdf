<?xml version="1.0"?>
<!-- Three-legged wall-climbing robot of Hazra & Hui (paper Sec. 4 data).
     Frames: trunk frame at the trunk centroid, z out of the wall; the trunk plane is z = h above the
     wall, which the loader sets through the planar base (see src/tripod_opt/model.py).
     Links are uniform slender rods: COM at mid-length, Izz = m L^2 / 12 about the COM.
     The trunk is a uniform equilateral-triangle plate of side a: Izz = m a^2 / 12, Ixx = Iyy = Izz / 2.
     Joint limits:
       hip   |q| <= pi/2: the hips sit at the midpoints of the trunk edges, so this keeps the thigh
             outside the trunk (docs/model.md, Reachability).
       knee  |q| <= 2.9 rad: mechanical stop short of folding the shank onto the thigh; the reach
             annulus of the optimiser keeps the knee on its IK branch.
       velocity 10.47 rad/s and effort 0.18 N m: an SG90-class micro servo (0.1 s per 60 deg,
             1.8 kg cm stall at 4.8 V), the "low power servo" class the paper concludes is sufficient.
-->
<robot name="tripod">
  <link name="trunk">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="4.5e-05" ixy="0" ixz="0" iyy="4.5e-05" iyz="0" izz="9e-05"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.069282" length="0.005"/></geometry>
    </visual>
  </link>
  <!-- leg 1: hip at the midpoint of a trunk edge, radial direction 30 deg -->
  <link name="thigh_1">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="2.66666666667e-07" iyz="0" izz="2.66666666667e-07"/>
    </inertial>
    <visual><origin xyz="0.02 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.002" length="0.04"/></geometry></visual>
  </link>
  <link name="shank_1">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="3.6e-06" iyz="0" izz="3.6e-06"/>
    </inertial>
    <visual><origin xyz="0.03 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.002" length="0.06"/></geometry></visual>
  </link>
  <link name="foot_1"/>
  <joint name="hip_1" type="revolute">
    <parent link="trunk"/>
    <child link="thigh_1"/>
    <origin xyz="0.03 0.0173205080757 0" rpy="0 0 0.523598775598"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="10.47" effort="0.18"/>
  </joint>
  <joint name="knee_1" type="revolute">
    <parent link="thigh_1"/>
    <child link="shank_1"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" velocity="10.47" effort="0.18"/>
  </joint>
  <!-- tip pin: the foot touches the wall a height h below the shank tip (paper D-H row "Tip point") -->
  <joint name="foot_1_pin" type="fixed">
    <parent link="shank_1"/>
    <child link="foot_1"/>
    <origin xyz="0.06 0 -0.05" rpy="0 0 0"/>
  </joint>
  <!-- leg 2: hip at the midpoint of a trunk edge, radial direction 150 deg -->
  <link name="thigh_2">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="2.66666666667e-07" iyz="0" izz="2.66666666667e-07"/>
    </inertial>
    <visual><origin xyz="0.02 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.002" length="0.04"/></geometry></visual>
  </link>
  <link name="shank_2">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="3.6e-06" iyz="0" izz="3.6e-06"/>
    </inertial>
    <visual><origin xyz="0.03 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.002" length="0.06"/></geometry></visual>
  </link>
  <link name="foot_2"/>
  <joint name="hip_2" type="revolute">
    <parent link="trunk"/>
    <child link="thigh_2"/>
    <origin xyz="-0.03 0.0173205080757 0" rpy="0 0 2.61799387799"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="10.47" effort="0.18"/>
  </joint>
  <joint name="knee_2" type="revolute">
    <parent link="thigh_2"/>
    <child link="shank_2"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" velocity="10.47" effort="0.18"/>
  </joint>
  <!-- tip pin: the foot touches the wall a height h below the shank tip (paper D-H row "Tip point") -->
  <joint name="foot_2_pin" type="fixed">
    <parent link="shank_2"/>
    <child link="foot_2"/>
    <origin xyz="0.06 0 -0.05" rpy="0 0 0"/>
  </joint>
  <!-- leg 3: hip at the midpoint of a trunk edge, radial direction 270 deg -->
  <link name="thigh_3">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="2.66666666667e-07" iyz="0" izz="2.66666666667e-07"/>
    </inertial>
    <visual><origin xyz="0.02 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.002" length="0.04"/></geometry></visual>
  </link>
  <link name="shank_3">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="3.6e-06" iyz="0" izz="3.6e-06"/>
    </inertial>
    <visual><origin xyz="0.03 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.002" length="0.06"/></geometry></visual>
  </link>
  <link name="foot_3"/>
  <joint name="hip_3" type="revolute">
    <parent link="trunk"/>
    <child link="thigh_3"/>
    <origin xyz="-6.36345143235e-18 -0.0346410161514 0" rpy="0 0 4.71238898038"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" velocity="10.47" effort="0.18"/>
  </joint>
  <joint name="knee_3" type="revolute">
    <parent link="thigh_3"/>
    <child link="shank_3"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" velocity="10.47" effort="0.18"/>
  </joint>
  <!-- tip pin: the foot touches the wall a height h below the shank tip (paper D-H row "Tip point") -->
  <joint name="foot_3_pin" type="fixed">
    <parent link="shank_3"/>
    <child link="foot_3"/>
    <origin xyz="0.06 0 -0.05" rpy="0 0 0"/>
  </joint>
</robot>
