<!-- A depth image and its camera_info to a cloud, as the standard ROS RGB-D pipeline makes it:
     depth_image_proc's point_cloud_xyz nodelet in a nodelet manager, into which fbet_server can be
     loaded too (fbet.launch manager:=...), so that the cloud is passed without copying. -->
<launch>
  <arg name="manager" doc="the nodelet manager started here"/>
  <arg name="depth_image" doc="depth image topic: 16UC1 (mm) or 32FC1 (m), rectified"/>
  <arg name="camera_info" doc="its camera_info topic"/>
  <arg name="points" doc="the cloud topic published"/>

  <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"/>
  <node pkg="nodelet" type="nodelet" name="point_cloud_xyz" output="screen"
        args="load depth_image_proc/point_cloud_xyz $(arg manager)">
    <remap from="image_rect" to="$(arg depth_image)"/>
    <remap from="camera_info" to="$(arg camera_info)"/>
    <remap from="points" to="$(arg points)"/>
  </node>
</launch>
