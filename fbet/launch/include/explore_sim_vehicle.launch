<!-- One simulated vehicle's fbet_frontier, for explore_sim.launch: in the namespace ns (/ for a
     single vehicle), flying the frame robot_frame, with the world's bounds as its exploration box.
     With several vehicles it shares its goal on team_goals_topic, and its blacklisted regions on
     /team_blacklist. -->
<launch>
  <arg name="ns"/>
  <arg name="robot_frame"/>
  <arg name="team_goals_topic"/>
  <arg name="world_file"/>
  <arg name="strategy"/>
  <arg name="sphere_radius_m"/>
  <arg name="min_cluster_size"/>
  <arg name="keep_goal"/>
  <arg name="min_goal_hold_s"/>
  <arg name="goal_shift_radius_m"/>
  <arg name="min_gain_fraction"/>
  <arg name="path_distance"/>
  <arg name="visible_gain"/>
  <arg name="cannot_see_cluster_radius_m"/>
  <arg name="goal_retries"/>
  <arg name="claim_radius_m"/>
  <arg name="autostart"/>
  <arg name="return_home"/>
  <arg name="interface"/>

  <group ns="$(arg ns)">
    <rosparam command="load" file="$(arg world_file)" ns="fbet_frontier"/>
    <node pkg="fbet" type="fbet_frontier" name="fbet_frontier" output="screen">
      <param name="server" value="/fbet_server"/>
      <param name="robot_frame" value="$(arg robot_frame)"/>
      <param name="team_goals_topic" value="$(arg team_goals_topic)"/>
      <param name="team_blacklist_topic" value="$(eval '/team_blacklist' if team_goals_topic else '')"/>
      <param name="claim_radius_m" value="$(arg claim_radius_m)"/>
      <param name="strategy" value="$(arg strategy)"/>
      <param name="sphere_radius_m" value="$(arg sphere_radius_m)"/>
      <param name="goal_timeout_s" value="20.0"/>
      <param name="min_cluster_size" value="$(arg min_cluster_size)"/>
      <param name="keep_goal" value="$(arg keep_goal)"/>
      <param name="min_goal_hold_s" value="$(arg min_goal_hold_s)"/>
      <param name="goal_shift_radius_m" value="$(arg goal_shift_radius_m)"/>
      <param name="min_gain_fraction" value="$(arg min_gain_fraction)"/>
      <param name="path_distance" value="$(arg path_distance)"/>
      <param name="visible_gain" value="$(arg visible_gain)"/>
      <param name="cannot_see_cluster_radius_m" value="$(arg cannot_see_cluster_radius_m)"/>
      <param name="goal_retries" value="$(arg goal_retries)"/>
      <param name="autostart" value="$(arg autostart)"/>
      <param name="return_home" value="$(arg return_home)"/>
      <param if="$(eval interface == 'action')" name="move_base_action" value="move_base"/>
    </node>
  </group>
</launch>
