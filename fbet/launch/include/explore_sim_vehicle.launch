<!-- One simulated vehicle's fbet_frontier, for explore_sim.launch robots:=N (N >= 2): in the
     namespace ns, flying the frame robot_frame, with the world's bounds as its exploration box. It
     shares its goal on /team_goals and its blacklisted regions on /team_blacklist. A single vehicle
     runs fbet.launch's fbet_frontier instead. With map_sharing scans the vehicle maps on board: its
     own fbet_server, on its own clouds, shares its scans on /team_scans (or, through the link
     simulator, on ns/fbet_server/scans, taking the others' from ns/shared_scans). -->
<launch>
  <arg name="ns"/>
  <arg name="robot_frame"/>
  <arg name="world_file"/>
  <arg name="strategy"/>
  <arg name="interface"/>
  <arg name="claim_radius_m"/>
  <arg name="autostart"/>
  <arg name="return_home"/>
  <arg name="sphere_radius_m"/>
  <arg name="min_cluster_size"/>
  <arg name="goal_timeout_s"/>
  <arg name="goal_retries"/>
  <arg name="keep_goal"/>
  <arg name="min_goal_hold_s"/>
  <arg name="goal_shift_radius_m"/>
  <arg name="min_gain_fraction"/>
  <arg name="path_distance"/>
  <arg name="visible_gain"/>
  <arg name="cannot_see_cluster_radius_m"/>
  <arg name="map_sharing"/>
  <arg name="link"/>
  <arg name="resolution"/>
  <arg name="max_range_m"/>
  <arg name="marker_max_z"/>

  <group ns="$(arg ns)">
    <param name="fbet_server/occupancy_max_z" value="$(arg marker_max_z)"/>
    <include if="$(eval map_sharing == 'scans')" file="$(find fbet)/launch/fbet_server.launch">
      <arg name="cloud_in" value="camera/depth/points"/>
      <arg name="resolution" value="$(arg resolution)"/>
      <arg name="max_range_m" value="$(arg max_range_m)"/>
      <arg name="vehicle_id" value="$(arg robot_frame)"/>
      <arg name="scans_out" value="$(eval 'fbet_server/scans' if link else '/team_scans')"/>
      <arg name="shared_scans" value="$(eval 'shared_scans' if link else '/team_scans')"/>
    </include>
    <include file="$(find fbet)/launch/include/fbet_frontier.launch">
      <arg name="server" value="$(eval '/' + ns + '/fbet_server' if map_sharing == 'scans' else '/fbet_server')"/>
      <arg name="robot_frame" value="$(arg robot_frame)"/>
      <arg name="strategy" value="$(arg strategy)"/>
      <arg name="bounds_file" value="$(arg world_file)"/>
      <arg name="move_base_action" value="$(eval 'move_base' if interface == 'action' else '')"/>
      <arg name="team_goals_topic" value="/team_goals"/>
      <arg name="team_blacklist_topic" value="/team_blacklist"/>
      <arg name="claim_radius_m" value="$(arg claim_radius_m)"/>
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
  </group>
</launch>
