<?xml version="1.0"?>
<!--
  Zenit-2 upper stage, the target debris of the thesis (section 4.1.1, Fig 4.1, Eq 4.1).

  Mass 9,000 kg, length 11 m, diameter 3.9 m. The link frame is the centre of mass; the stage's
  long axis is the link's y axis (the axis of the small principal moment in Eq 4.1).
  Inertia: Eq 4.1, a thick-walled open tube estimate, Ixx = Izz = 94,880 and Iyy = 46,295.5 kg m^2.

  Collision geometry: a compound of three cylinders along y. The thesis shows the Vortex model
  (Fig 4.1) but gives only the overall size, so the split is ours: the main stage body
  (r = 1.95 m, 8 m, y in [-2.5, 5.5]), the engine bay (r = 1.4 m, 1.5 m, y in [-4, -2.5]) and the
  nozzle (r = 0.9 m, 1.5 m, y in [-5.5, -4]): 11 m overall, 3.9 m across.
  URDF cylinders run along their own z axis; roll = pi/2 turns z onto -y.
-->
<robot name="zenit2_upper_stage">
  <link name="zenit2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="9000.0"/>
      <inertia ixx="94880.0" ixy="0" ixz="0" iyy="46295.5" iyz="0" izz="94880.0"/>
    </inertial>
    <collision name="main_body">
      <origin xyz="0 1.5 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="1.95" length="8.0"/></geometry>
    </collision>
    <collision name="engine_bay">
      <origin xyz="0 -3.25 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="1.4" length="1.5"/></geometry>
    </collision>
    <collision name="nozzle">
      <origin xyz="0 -4.75 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.9" length="1.5"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 1.5 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="1.95" length="8.0"/></geometry>
    </visual>
    <visual>
      <origin xyz="0 -3.25 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="1.4" length="1.5"/></geometry>
    </visual>
    <visual>
      <origin xyz="0 -4.75 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.9" length="1.5"/></geometry>
    </visual>
  </link>
</robot>
