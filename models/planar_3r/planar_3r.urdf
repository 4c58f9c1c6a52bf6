<?xml version="1.0"?>
<!--
  planar_3r: the planar 3R arm of the paper (Table I).

  Modified Denavit-Hartenberg (Khalil-Kleinfinger): frame j is frame j-1 translated by d_j along x_{j-1},
  then rotated by theta_j = q_j about z_{j-1}.  d_1 = 0, d_2 = 0.5 m, d_3 = 0.5 m.  Frame 4 (`tool`) is the fixed
  grasp frame, 0.2 m along x_3.  All joints are revolute about z; the arm moves in the x-y plane.

  Base inertial parameters (paper Table I): M_j [kg] and ZZ_j [kg m^2] about the joint-j axis, zero first moments,
  i.e. each link's centre of mass lies ON its own joint axis (inertial origin = joint origin).
  ixx = iyy = izz / 2 satisfies the triangle inequality and plays no role in planar motion.
-->
<robot name="planar_3r">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="2.5" ixy="0" ixz="0" iyy="2.5" iyz="0" izz="5"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="2.5" ixy="0" ixz="0" iyy="2.5" iyz="0" izz="5"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="1000" velocity="100"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="2" ixy="0" ixz="0" iyy="2" iyz="0" izz="4"/>
    </inertial>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
