<?xml version="1.0"?>
<!-- A thin square plate (2 cm thick), for the tunnelling and friction tests. -->
<robot name="plate">
  <link name="plate">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="100.0"/>
      <inertia ixx="33.34" ixy="0" ixz="0" iyy="33.34" iyz="0" izz="66.67"/>
    </inertial>
    <collision name="plate">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="2 2 0.02"/></geometry>
    </collision>
  </link>
</robot>
