<?xml version="1.0"?>
<!-- A 2-m sealed pipe, 0.2 m in diameter, carried by Phoenix and Eelume (config/missions/transport.yaml).
     Body frame at the pipe's centre, x along its axis (FRD like a vehicle). Mass budget in robot.yaml. -->
<robot name="pipe">
  <link name="pipe">
    <!-- thin-walled tube, m = 65 kg: I_xx = m r^2, I_yy = I_zz = m (r^2 / 2 + L^2 / 12) -->
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="65.0"/>
      <inertia ixx="0.65" ixy="0" ixz="0" iyy="21.9917" iyz="0" izz="21.9917"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.1" length="2.0"/></geometry>
      <material name="pipe_yellow"><color rgba="0.95 0.8 0.1 1"/></material></visual>
    <collision><origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.1" length="2.0"/></geometry></collision>
  </link>
  <!-- Grasp frames: the end-effector frame of the robot that holds it coincides with it. Phoenix's
       end-effector axes are its base's (arm in its x-z plane), so rotating the grasp 90 deg about z
       puts Phoenix level, heading east, across the pipe; Eelume's head holds the other end heading
       west (-90 deg). -->
  <link name="grasp_phoenix"/>
  <joint name="grasp_phoenix_fixed" type="fixed"><parent link="pipe"/><child link="grasp_phoenix"/>
    <origin xyz="-0.8 0 0" rpy="0 0 1.5707963267948966"/></joint>
  <link name="grasp_eelume"/>
  <joint name="grasp_eelume_fixed" type="fixed"><parent link="pipe"/><child link="grasp_eelume"/>
    <origin xyz="0.8 0 0" rpy="0 0 -1.5707963267948966"/></joint>
</robot>
