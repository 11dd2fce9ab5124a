<!-- Maps a recorded TUM RGB-D sequence (depth PNGs + ground-truth poses) with fbet_server. -->
<launch>
  <arg name="directory" default="$(optenv FBET_TUM_DIR)" doc="TUM RGB-D sequence folder"/>
  <arg name="rate_hz" default="1.5" doc="frame rate, Hz"/>
  <arg name="step" default="1" doc="use every step-th pixel in each direction"/>
  <arg name="resolution" default="0.05" doc="m"/>
  <arg name="max_range_m" default="5.0" doc="m"/>
  <arg name="sim_time" default="true" doc="publish in simulated time, in lockstep with the server"/>
  <arg name="output_dir" default="$(optenv PWD /tmp)/fbet_output" doc="where the map and summary go"/>
  <arg name="demo" default="true" doc="run mapping_demo, which ends the launch after the last frame"/>
  <arg name="rviz" default="false"/>
  <arg name="input" default="cloud" doc="cloud: tum_player's cloud; depth: its depth image through depth_image_proc's point_cloud_xyz (the standard pipeline), fbet_server a nodelet beside it"/>
  <arg name="depth_encoding" default="32FC1" doc="with input depth: 32FC1 (m) or 16UC1 (mm)"/>
  <arg name="depth" value="$(eval input == 'depth')"/>

  <param name="/use_sim_time" value="$(arg sim_time)"/>
  <include file="$(find fbet)/launch/fbet.launch">
    <arg name="cloud_in" value="camera/depth/points"/>
    <arg name="resolution" value="$(arg resolution)"/>
    <arg name="max_range_m" value="$(arg max_range_m)"/>
    <arg name="robot_frame" value="camera_depth_optical_frame"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="manager" value="$(eval 'fbet_nodelet_manager' if depth else '')"/>
  </include>
  <include if="$(arg depth)" file="$(find fbet)/launch/include/depth_to_cloud.launch">
    <arg name="manager" value="fbet_nodelet_manager"/>
    <arg name="depth_image" value="camera/depth/image_rect"/>
    <arg name="camera_info" value="camera/depth/camera_info"/>
    <arg name="points" value="camera/depth/points"/>
  </include>
  <node pkg="fbet" type="tum_player" name="tum_player" output="screen">
    <param name="directory" value="$(arg directory)"/>
    <param name="rate_hz" value="$(arg rate_hz)"/>
    <param name="step" value="$(arg step)"/>
    <param name="lockstep" value="$(arg sim_time)"/>
    <param name="output" value="$(arg input)"/>
    <param name="depth_encoding" value="$(arg depth_encoding)"/>
    <remap from="map_updates" to="fbet_server/map_updates"/>
  </node>
  <node if="$(arg demo)" pkg="fbet" type="mapping_demo" name="mapping_demo" output="screen" required="true">
    <param name="output_dir" value="$(arg output_dir)"/>
    <remap from="map_updates" to="fbet_server/map_updates"/>
    <remap from="sensor_done" to="tum_player/done"/>
    <remap from="get_changes" to="fbet_server/get_changes"/>
    <remap from="save_map" to="fbet_server/save_map"/>
  </node>
</launch>
