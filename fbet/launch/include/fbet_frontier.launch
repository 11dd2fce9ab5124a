<!-- fbet_frontier as both fbet.launch (a robot) and explore_sim.launch (the simulation) start it,
     so that both run it with the same parameters. Every tuning argument left empty gives the
     node's own default, the one the benchmarks ran. clear_params: on a master that stays up, a
     value set by an earlier launch does not carry over into this one. -->
<launch>
  <arg name="frame_id" default="map" doc="fixed frame of the map"/>
  <arg name="robot_frame" default="base_link" doc="frame whose origin is P_O in Eq. (1)"/>
  <arg name="server" default="fbet_server" doc="fbet_server's name"/>
  <arg name="strategy" default="fbet" doc="fbet (Eq. 1, depth-first), paper (as published), nearest, gain or tour (a global tour of the clusters)"/>
  <arg name="bounds" default="" doc="exploration box [xmin, ymin, zmin, xmax, ymax, zmax], m; empty: none"/>
  <arg name="bounds_file" default="" doc="a YAML file whose 'bounds' key is the exploration box (a world file); empty: none"/>
  <arg name="move_base_action" default="" doc="send goals as this move_base action; empty: publish ~goal only"/>
  <arg name="team_goals_topic" default="" doc="several vehicles: the shared topic of goals; empty: alone"/>
  <arg name="team_blacklist_topic" default="" doc="several vehicles: the shared topic of blacklisted regions"/>
  <arg name="claim_radius_m" default="" doc="several vehicles: no goal within this distance of another's, m"/>
  <arg name="autostart" default="" doc="false: start paused, until ~resume"/>
  <arg name="return_home" default="" doc="fly back to the start once exploration is complete"/>
  <arg name="sphere_radius_m" default="" doc="R of Eq. (1), m (fbet, nearest, gain: 1.5; paper: the server's sensor_model/max_range)"/>
  <arg name="min_cluster_size" default="" doc="smaller frontier clusters are ignored, cells"/>
  <arg name="goal_timeout_s" default="" doc="a goal the robot has not come 0.1 m closer to for this long is given up, s"/>
  <arg name="goal_retries" default="" doc="how often a region of a goal given up is tried again once nothing else is left"/>
  <arg name="keep_goal" default="" doc="keep the goal while it is a frontier"/>
  <arg name="min_goal_hold_s" default="" doc="new candidates compete with the goal only once it is held this long, s"/>
  <arg name="goal_shift_radius_m" default="" doc="a goal that stops being a frontier moves to a frontier cell within this distance, m"/>
  <arg name="min_gain_fraction" default="" doc="a frontier whose Eq. (1) sphere has less than this share unknown waits while a richer one is left"/>
  <arg name="path_distance" default="" doc="distances by path length through the known free space (needs bounds)"/>
  <arg name="visible_gain" default="" doc="Eq. (1) counts only the unknown cells seen from the candidate (needs bounds)"/>
  <arg name="cannot_see_cluster_radius_m" default="" doc="a goal aborted as cannot be seen also blacklists its frontier cluster within this distance, m"/>

  <node pkg="fbet" type="fbet_frontier" name="fbet_frontier" output="screen" clear_params="true">
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="robot_frame" value="$(arg robot_frame)"/>
    <param name="server" value="$(arg server)"/>
    <param name="strategy" value="$(arg strategy)"/>
    <rosparam if="$(eval bounds != '')" param="bounds" subst_value="true">$(arg bounds)</rosparam>
    <rosparam if="$(eval bounds_file != '')" command="load" file="$(arg bounds_file)"/>
    <param unless="$(eval move_base_action == '')" name="move_base_action" value="$(arg move_base_action)"/>
    <param unless="$(eval team_goals_topic == '')" name="team_goals_topic" value="$(arg team_goals_topic)"/>
    <param unless="$(eval team_blacklist_topic == '')" name="team_blacklist_topic" value="$(arg team_blacklist_topic)"/>
    <param unless="$(eval claim_radius_m == '')" name="claim_radius_m" value="$(arg claim_radius_m)"/>
    <param unless="$(eval autostart == '')" name="autostart" value="$(arg autostart)"/>
    <param unless="$(eval return_home == '')" name="return_home" value="$(arg return_home)"/>
    <param unless="$(eval sphere_radius_m == '')" name="sphere_radius_m" value="$(arg sphere_radius_m)"/>
    <param unless="$(eval min_cluster_size == '')" name="min_cluster_size" value="$(arg min_cluster_size)"/>
    <param unless="$(eval goal_timeout_s == '')" name="goal_timeout_s" value="$(arg goal_timeout_s)"/>
    <param unless="$(eval goal_retries == '')" name="goal_retries" value="$(arg goal_retries)"/>
    <param unless="$(eval keep_goal == '')" name="keep_goal" value="$(arg keep_goal)"/>
    <param unless="$(eval min_goal_hold_s == '')" name="min_goal_hold_s" value="$(arg min_goal_hold_s)"/>
    <param unless="$(eval goal_shift_radius_m == '')" name="goal_shift_radius_m" value="$(arg goal_shift_radius_m)"/>
    <param unless="$(eval min_gain_fraction == '')" name="min_gain_fraction" value="$(arg min_gain_fraction)"/>
    <param unless="$(eval path_distance == '')" name="path_distance" value="$(arg path_distance)"/>
    <param unless="$(eval visible_gain == '')" name="visible_gain" value="$(arg visible_gain)"/>
    <param unless="$(eval cannot_see_cluster_radius_m == '')" name="cannot_see_cluster_radius_m" value="$(arg cannot_see_cluster_radius_m)"/>
  </node>
</launch>
