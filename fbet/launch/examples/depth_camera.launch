<!-- fbet on a robot whose RGB-D driver publishes a depth image and its camera_info (openni2_launch,
     realsense2_camera, or any driver with depth only): depth_image_proc's point_cloud_xyz makes the
     cloud, and fbet_server runs as a nodelet in the same manager (no copy of the cloud). The
     depth image's frame is the optical frame: tf must reach it from frame_id. -->
<launch>
  <arg name="depth_image" default="camera/depth/image_rect_raw" doc="16UC1 (mm) or 32FC1 (m), rectified"/>
  <arg name="camera_info" default="camera/depth/camera_info"/>
  <arg name="resolution" default="0.05" doc="m"/>
  <arg name="robot_frame" default="base_link"/>
  <arg name="max_range_m" default="4.0" doc="fbet_server's sensor_model/max_range, m"/>
  <arg name="bounds" default="" doc="exploration box [xmin, ymin, zmin, xmax, ymax, zmax], m; empty: none"/>
  <arg name="move_base_action" default="" doc="send goals as this move_base action; empty: publish ~goal only"/>
  <arg name="rviz" default="false"/>

  <include file="$(find fbet)/launch/include/depth_to_cloud.launch">
    <arg name="manager" value="fbet_nodelet_manager"/>
    <arg name="depth_image" value="$(arg depth_image)"/>
    <arg name="camera_info" value="$(arg camera_info)"/>
    <arg name="points" value="camera/depth/points"/>
  </include>
  <include file="$(find fbet)/launch/fbet.launch">
    <arg name="cloud_in" value="camera/depth/points"/>
    <arg name="manager" value="fbet_nodelet_manager"/>
    <arg name="resolution" value="$(arg resolution)"/>
    <arg name="robot_frame" value="$(arg robot_frame)"/>
    <arg name="max_range_m" value="$(arg max_range_m)"/>
    <arg name="bounds" value="$(arg bounds)"/>
    <arg name="move_base_action" value="$(arg move_base_action)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
</launch>
