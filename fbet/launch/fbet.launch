<!-- fbet on a robot: fbet_server maps the cloud topic, fbet_frontier publishes the exploration goal
     (and sends it as a move_base action with move_base_action:=move_base).
     Needs tf from the cloud's frame and from robot_frame to frame_id.
     Tuning arguments left empty give fbet_frontier's defaults, the ones the benchmarks ran. -->
<launch>
  <arg name="cloud_in" default="cloud_in" doc="input PointCloud2 topic"/>
  <arg name="resolution" default="0.05" doc="cell edge, m"/>
  <arg name="frame_id" default="map" doc="fixed frame of the map"/>
  <arg name="robot_frame" default="base_link" doc="frame whose origin is P_O in Eq. (1)"/>
  <arg name="max_range_m" default="5.0" doc="fbet_server's sensor_model/max_range, m"/>
  <arg name="map_file" default="" doc=".bt map loaded at start"/>
  <arg name="strategy" default="fbet" doc="fbet (Eq. 1, depth-first), paper (as published), nearest, gain or tour (a global tour of the clusters)"/>
  <arg name="bounds" default="" doc="exploration box [xmin, ymin, zmin, xmax, ymax, zmax], m; empty: none"/>
  <arg name="bounds_file" default="" doc="a YAML file whose 'bounds' key is the exploration box; empty: none"/>
  <arg name="move_base_action" default="" doc="send goals as this move_base action; empty: publish ~goal only"/>
  <arg name="frontier" default="true" doc="start fbet_frontier"/>
  <arg name="manager" default="" doc="a nodelet manager to load fbet_server into; empty: a node of its own"/>
  <arg name="rviz" default="false"/>
  <arg name="vehicle_id" default="" doc="map sharing: this vehicle's name in the scans fbet_server shares (empty: no sharing)"/>
  <arg name="scans_out" default="fbet_server/scans" doc="map sharing: where its scans go (/team_scans: one topic for the team)"/>
  <arg name="shared_scans" default="shared_scans" doc="map sharing: where the other vehicles' scans come from (/team_scans)"/>
  <arg name="autostart" default="" doc="false: start paused, until ~resume (empty: the node's default)"/>
  <arg name="return_home" default="" doc="fly back to the start once exploration is complete (empty: the node's default)"/>
  <arg name="sphere_radius_m" default="" doc="R of Eq. (1), m (fbet, nearest, gain: 1.5; paper: the server's sensor_model/max_range) (empty: the node's default)"/>
  <arg name="min_cluster_size" default="" doc="smaller frontier clusters are ignored, cells (empty: the node's default)"/>
  <arg name="goal_timeout_s" default="" doc="a goal the robot has not come 0.1 m closer to for this long is given up, s (empty: the node's default)"/>
  <arg name="goal_retries" default="" doc="how often a region of a goal given up is tried again once nothing else is left (empty: the node's default)"/>
  <arg name="keep_goal" default="" doc="keep the goal while it is a frontier (empty: the node's default)"/>
  <arg name="min_goal_hold_s" default="" doc="new candidates compete with the goal only once it is held this long, s (empty: the node's default)"/>
  <arg name="goal_shift_radius_m" default="" doc="a goal that stops being a frontier moves to a frontier cell within this distance, m (empty: the node's default)"/>
  <arg name="min_gain_fraction" default="" doc="a frontier whose Eq. (1) sphere has less than this share unknown waits while a richer one is left (empty: the node's default)"/>
  <arg name="path_distance" default="" doc="distances by path length through the known free space (needs bounds) (empty: the node's default)"/>
  <arg name="visible_gain" default="" doc="Eq. (1) counts only the unknown cells seen from the candidate (needs bounds) (empty: the node's default)"/>
  <arg name="cannot_see_cluster_radius_m" default="" doc="a goal aborted as cannot be seen also blacklists its frontier cluster within this distance, m (empty: the node's default)"/>

  <include file="$(find fbet)/launch/fbet_server.launch">
    <arg name="cloud_in" value="$(arg cloud_in)"/>
    <arg name="resolution" value="$(arg resolution)"/>
    <arg name="frame_id" value="$(arg frame_id)"/>
    <arg name="max_range_m" value="$(arg max_range_m)"/>
    <arg name="map_file" value="$(arg map_file)"/>
    <arg name="manager" value="$(arg manager)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="vehicle_id" value="$(arg vehicle_id)"/>
    <arg name="scans_out" value="$(arg scans_out)"/>
    <arg name="shared_scans" value="$(arg shared_scans)"/>
  </include>
  <include if="$(arg frontier)" file="$(find fbet)/launch/include/fbet_frontier.launch">
    <arg name="robot_frame" value="$(arg robot_frame)"/>
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="bounds" value="$(arg bounds)"/>
    <arg name="bounds_file" value="$(arg bounds_file)"/>
    <arg name="move_base_action" value="$(arg move_base_action)"/>
    <arg name="autostart" value="$(arg autostart)"/>
    <arg name="return_home" value="$(arg return_home)"/>
    <arg name="sphere_radius_m" value="$(arg sphere_radius_m)"/>
    <arg name="min_cluster_size" value="$(arg min_cluster_size)"/>
    <arg name="goal_timeout_s" value="$(arg goal_timeout_s)"/>
    <arg name="goal_retries" value="$(arg goal_retries)"/>
    <arg name="keep_goal" value="$(arg keep_goal)"/>
    <arg name="min_goal_hold_s" value="$(arg min_goal_hold_s)"/>
    <arg name="goal_shift_radius_m" value="$(arg goal_shift_radius_m)"/>
    <arg name="min_gain_fraction" value="$(arg min_gain_fraction)"/>
    <arg name="path_distance" value="$(arg path_distance)"/>
    <arg name="visible_gain" value="$(arg visible_gain)"/>
    <arg name="cannot_see_cluster_radius_m" value="$(arg cannot_see_cluster_radius_m)"/>
  </include>
</launch>
