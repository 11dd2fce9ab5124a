<!-- fbet on a robot: fbet_server maps the cloud topic, fbet_frontier publishes the exploration goal.
     Needs tf from the cloud's frame and from robot_frame to frame_id. -->
<launch>
  <arg name="cloud_in" default="cloud_in" doc="input PointCloud2 topic"/>
  <arg name="resolution" default="0.05" doc="cell edge, m"/>
  <arg name="frame_id" default="map" doc="fixed frame of the map"/>
  <arg name="robot_frame" default="base_link" doc="frame whose origin is P_O in Eq. (1)"/>
  <arg name="max_range_m" default="5.0" doc="sensor_model/max_range, m"/>
  <arg name="map_file" default="" doc=".bt map loaded at start"/>
  <arg name="strategy" default="fbet" doc="fbet (Eq. 1, depth-first), paper (as published), nearest or gain"/>
  <arg name="sphere_radius_m" default="1.5" doc="R of Eq. (1), m"/>
  <arg name="bounds" default="" doc="exploration box [xmin, ymin, zmin, xmax, ymax, zmax], m; empty: none"/>
  <arg name="frontier" default="true" doc="start fbet_frontier"/>
  <arg name="manager" default="" doc="a nodelet manager to load fbet_server into; empty: a node of its own"/>
  <arg name="rviz" default="false"/>

  <include file="$(find fbet)/launch/fbet_server.launch">
    <arg name="cloud_in" value="$(arg cloud_in)"/>
    <arg name="resolution" value="$(arg resolution)"/>
    <arg name="frame_id" value="$(arg frame_id)"/>
    <arg name="max_range_m" value="$(arg max_range_m)"/>
    <arg name="map_file" value="$(arg map_file)"/>
    <arg name="manager" value="$(arg manager)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <node if="$(arg frontier)" pkg="fbet" type="fbet_frontier" name="fbet_frontier" output="screen">
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="robot_frame" value="$(arg robot_frame)"/>
    <param name="strategy" value="$(arg strategy)"/>
    <param name="sphere_radius_m" value="$(arg sphere_radius_m)"/>
    <rosparam if="$(eval bounds != '')" param="bounds" subst_value="true">$(arg bounds)</rosparam>
  </node>
</launch>
