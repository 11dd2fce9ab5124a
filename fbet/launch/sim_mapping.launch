<!-- The mapping demo: the simulated RGB-D camera flies a scripted path through a box world,
     fbet_server maps it, mapping_demo prints progress and a summary and saves the map.
     Runs in simulated time, in lockstep: each frame is inserted before the next is rendered. -->
<launch>
  <arg name="world" default="office" doc="built-in world name"/>
  <arg name="world_file" default="$(find fbet)/worlds/$(arg world).yaml" doc="or any world file"/>
  <arg name="path_file" default="$(find fbet)/worlds/office_path.yaml" doc="waypoints of the flight"/>
  <arg name="resolution" default="0.05" doc="m"/>
  <arg name="width" default="320" doc="camera image width, px"/>
  <arg name="height" default="240" doc="camera image height, px"/>
  <arg name="rate_hz" default="10.0" doc="camera frame rate, Hz (simulated time)"/>
  <arg name="noise_stddev_m" default="0.0" doc="depth noise at 1 m, m"/>
  <arg name="camera_max_range_m" default="4.0" doc="the farthest depth the camera returns, m"/>
  <arg name="max_range_m" default="5.0" doc="fbet_server's sensor_model/max_range, m"/>
  <arg name="output_dir" default="$(optenv PWD /tmp)/fbet_output" doc="where the map and summary go"/>
  <arg name="demo" default="true" doc="run mapping_demo, which ends the launch when the flight is done"/>
  <arg name="frontier" default="true" doc="run fbet_frontier on the map too"/>
  <arg name="rviz" default="false"/>

  <param name="/use_sim_time" value="true"/>
  <include file="$(find fbet)/launch/fbet.launch">
    <arg name="bounds_file" value="$(arg world_file)"/>  <!-- the world's bounds: the exploration box -->
    <arg name="cloud_in" value="camera/depth/points"/>
    <arg name="resolution" value="$(arg resolution)"/>
    <arg name="frontier" value="$(arg frontier)"/>
    <arg name="max_range_m" value="$(arg max_range_m)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <node pkg="fbet" type="sim_camera" name="sim_camera" output="screen">
    <param name="world" value="$(arg world_file)"/>
    <param name="path_file" value="$(arg path_file)"/>
    <param name="width" value="$(arg width)"/>
    <param name="height" value="$(arg height)"/>
    <param name="rate_hz" value="$(arg rate_hz)"/>
    <param name="noise_stddev_m" value="$(arg noise_stddev_m)"/>
    <param name="camera_max_range_m" value="$(arg camera_max_range_m)"/>
    <remap from="map_updates" to="fbet_server/map_updates"/>
  </node>
  <node if="$(arg demo)" pkg="fbet" type="mapping_demo" name="mapping_demo" output="screen" required="true">
    <param name="world" value="$(arg world_file)"/>
    <param name="output_dir" value="$(arg output_dir)"/>
    <remap from="map_updates" to="fbet_server/map_updates"/>
    <remap from="sensor_done" to="sim_camera/done"/>
    <remap from="get_changes" to="fbet_server/get_changes"/>
    <remap from="save_map" to="fbet_server/save_map"/>
  </node>
</launch>
