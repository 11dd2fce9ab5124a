<!-- fbet on a robot with an OpenNI2 RGB-D camera (Asus Xtion, as in the paper) whose pose comes
     from tf (odometry, motion capture or SLAM): the driver's registered cloud goes to cloud_in, and
     fbet_server runs as a nodelet in the driver's manager, so that the clouds are not serialised.
     Needs the openni2_launch package (not in Debian: install it with your ROS distribution). -->
<launch>
  <arg name="camera" default="camera"/>
  <arg name="resolution" default="0.05"/>
  <arg name="robot_frame" default="base_link"/>
  <arg name="rviz" default="false"/>

  <include file="$(find openni2_launch)/launch/openni2.launch">
    <arg name="camera" value="$(arg camera)"/>
    <arg name="depth_registration" value="true"/>
  </include>
  <include file="$(find fbet)/launch/fbet.launch">
    <arg name="cloud_in" value="$(arg camera)/depth_registered/points"/>
    <arg name="resolution" value="$(arg resolution)"/>
    <arg name="robot_frame" value="$(arg robot_frame)"/>
    <arg name="max_range_m" value="4.0"/>
    <arg name="manager" value="$(arg camera)/$(arg camera)_nodelet_manager"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
</launch>
