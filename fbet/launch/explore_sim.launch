<!-- Closed-loop exploration in simulation: the simulated MAV carries the RGB-D camera and flies to
     fbet_frontier's goals until exploration is complete or the time limit passes, then writes the
     report to output_dir. Deterministic in simulated time (lockstep) unless realtime:=true.
     robots:=N (2 to 4): N MAVs from the world's starts, each with its fbet_frontier in its
     namespace (mav0, mav1, ...) and its frames (mav0/base_link, ...), on one fbet_server
     (map_sharing:=central), or each with its own fbet_server sharing scans (map_sharing:=scans),
     over a link that can lose, delay and cut them (link:=true, wall-clock time only). -->
<launch>
  <arg name="world" default="office" doc="office, meeting_room, floor or small_room"/>
  <arg name="world_file" default="$(find fbet)/worlds/$(arg world).yaml" doc="or any world file"/>
  <arg name="strategy" default="fbet" doc="fbet (Eq. 1, depth-first), paper (as published), nearest, gain or tour (a global tour of the clusters)"/>
  <arg name="interface" default="action" doc="action: fbet_frontier sends its goals as the move_base action that sim_mav serves; topic: sim_mav follows ~goal and calls ~blacklist"/>
  <arg name="autostart" default="" doc="false: fbet_frontier starts paused, until ~resume (empty: the node's default, true)"/>
  <arg name="return_home" default="" doc="fly back to the start once exploration is complete (empty: the node's default, false)"/>
  <arg name="resolution" default="0.1" doc="map resolution, m"/>
  <arg name="width" default="160" doc="camera image width, px"/>
  <arg name="height" default="120" doc="camera image height, px"/>
  <arg name="rate_hz" default="10.0" doc="camera frame rate, Hz"/>
  <arg name="camera_max_range_m" default="8.0" doc="farthest depth the camera returns, m"/>
  <arg name="max_range_m" default="4.0" doc="sensor_model/max_range: longer rays only clear free space up to it, m"/>
  <arg name="time_limit_s" default="600.0" doc="simulated time limit, s"/>
  <arg name="seed" default="0" doc="seed of the depth noise"/>
  <arg name="noise_stddev_m" default="0.0" doc="depth noise at 1 m, m"/>
  <arg name="pose_drift_m" default="0.0" doc="drift of the pose estimate the map is built from (random walk), m per sqrt(s)"/>
  <arg name="pose_drift_z_m" default="0.0" doc="its drift in z (0: an altitude reference, a barometer or range finder fused into the estimate), m per sqrt(s)"/>
  <arg name="pose_drift_yaw_rad" default="0.0" doc="its yaw drift, rad per sqrt(s)"/>
  <arg name="pose_noise_m" default="0.0" doc="jitter of the published pose, m"/>
  <arg name="pose_noise_yaw_rad" default="0.0" doc="jitter of the published yaw, rad"/>
  <arg name="max_speed_mps" default="0.5" doc="m/s"/>
  <arg name="yaw_rate_radps" default="0.75" doc="rad/s"/>
  <arg name="radius_m" default="0.2" doc="MAV radius, m"/>
  <arg name="vertical_margin_m" default="0.0" doc="MAV planned clearance above and below obstacles, beyond the radius and the clearance margin (for a drifting pose), m"/>
  <arg name="plan_resolution_m" default="0.1" doc="cell of the MAV's planning grid, m (coarser plans faster in a large world)"/>
  <arg name="view_max_m" default="2.0" doc="farthest horizontal distance of the MAV's view of a goal, m"/>
  <arg name="obstacle_sightings" default="" doc="a cell the map showed occupied this often stays an obstacle for the MAV's planner once cleared (empty: sim_mav's default, 2 with depth or pose noise, else 1)"/>
  <arg name="forget_detached_obstacles" default="" doc="such a cell is passable again once no occupied cell is next to it, the specks of depth noise (empty: sim_mav's default, true with depth noise, else false)"/>
  <arg name="keep_way_in_view" default="" doc="the MAV turns before it flies a way outside its camera's horizontal field, and turns on the way no further than keeps it inside (empty: sim_mav's default, true with pose noise, else false)"/>
  <arg name="sphere_radius_m" default="" doc="R of Eq. (1), m (empty: the node's default, 1.5; paper: fbet_server's max_range_m)"/>
  <arg name="min_cluster_size" default="" doc="smaller frontier clusters are ignored, cells (empty: the node's default, 5)"/>
  <arg name="goal_retries" default="" doc="how often a region of a goal given up is tried again once nothing else is left (empty: the node's default, 1)"/>
  <arg name="keep_goal" default="" doc="keep the goal while it is a frontier (empty: the node's default, false)"/>
  <arg name="min_goal_hold_s" default="" doc="new candidates compete with the goal only once it is held this long, s (empty: the node's default, fbet 2, others 0)"/>
  <arg name="goal_shift_radius_m" default="" doc="a goal that stops being a frontier moves to a frontier cell within this distance, m (empty: the node's default, fbet 1, others 0)"/>
  <arg name="min_gain_fraction" default="" doc="a frontier whose Eq. (1) sphere has less than this share unknown waits while a richer one is left (empty: the node's default, fbet 0.3, others 0)"/>
  <arg name="path_distance" default="" doc="distances by path length through the known free space (empty: the node's default, fbet true with bounds, others false)"/>
  <arg name="visible_gain" default="" doc="Eq. (1) counts only the unknown cells seen from the candidate (empty: the node's default, false)"/>
  <arg name="cannot_see_cluster_radius_m" default="" doc="a goal aborted as cannot be seen also blacklists its frontier cluster within this distance, m (empty: the node's default, fbet 1.5, others 0)"/>
  <arg name="goal_timeout_s" default="" doc="a goal not come 0.1 m closer to for this long is given up, s (empty: the node's default, 20)"/>
  <arg name="realtime" default="false" doc="run in wall-clock time instead of lockstep simulated time"/>
  <arg name="output_dir" default="$(optenv PWD /tmp)/fbet_output" doc="where the report goes"/>
  <arg name="marker_max_z" default="2.9" doc="cells above are left out of the map markers (the ceiling), m"/>
  <arg name="end_launch" default="true" doc="the launch ends with the run (sim_mav is required); tools/demo.sh ends it itself"/>
  <arg name="robots" default="1" doc="how many MAVs explore together (1 to 4)"/>
  <arg name="claim_radius_m" default="" doc="with several MAVs: no goal within this distance of another's, m (empty: the node's default, 1.5)"/>
  <arg name="rviz" default="false"/>
  <arg name="map_sharing" default="central" doc="robots >= 2: central (one fbet_server for all) or scans (one per vehicle, on board, sharing what each inserted)"/>
  <arg name="link" default="false" doc="map_sharing scans: the scans cross fbet_link_sim (with realtime:=true), not one perfect topic"/>
  <arg name="link_loss" default="0.0" doc="link: probability that a scan is lost"/>
  <arg name="link_latency_s" default="0.0" doc="link: delay of every message, s"/>
  <arg name="link_jitter_s" default="0.0" doc="link: up to this much more delay, at random (reorders), s"/>
  <arg name="link_bandwidth_kBps" default="0.0" doc="link: bytes a second per sender, kB/s (0: no cap)"/>
  <arg name="link_outages" default="" doc="link: outages, 'vehicle:start_s:duration_s' separated by spaces (mav1:60:30)"/>
  <arg name="camera_output" default="cloud" doc="cloud: sim_mav publishes its clouds; depth: depth images and camera_info through depth_image_proc's point_cloud_xyz (the standard pipeline), fbet_server a nodelet beside it"/>

  <param name="/use_sim_time" value="$(eval not realtime)"/>
  <param name="fbet_server/occupancy_max_z" value="$(arg marker_max_z)"/>
  <!-- The robot's launch file: one vehicle runs its fbet_frontier, with the world's bounds and
       sim_mav as its move_base action server; the tuning arguments go through unchanged. -->
  <include if="$(eval map_sharing == 'central')" file="$(find fbet)/launch/fbet.launch" pass_all_args="true">
    <arg name="cloud_in" value="camera/depth/points"/>
    <arg name="frontier" value="$(eval robots == 1)"/>
    <arg name="bounds_file" value="$(arg world_file)"/>
    <arg name="move_base_action" value="$(eval 'move_base' if interface == 'action' else '')"/>
    <arg name="manager" value="$(eval 'fbet_nodelet_manager' if camera_output == 'depth' else '')"/>
  </include>
  <include if="$(eval camera_output == 'depth')" file="$(find fbet)/launch/include/depth_to_cloud.launch">
    <arg name="manager" value="fbet_nodelet_manager"/>
    <arg name="depth_image" value="camera/depth/image_rect"/>
    <arg name="camera_info" value="camera/depth/camera_info"/>
    <arg name="points" value="camera/depth/points"/>
  </include>
  <!-- Several vehicles: one fbet_frontier each, in its namespace. roslaunch has no loops. -->
  <include if="$(eval robots >= 2)" file="$(find fbet)/launch/include/explore_sim_vehicle.launch" pass_all_args="true">
    <arg name="ns" value="mav0"/>
    <arg name="robot_frame" value="mav0/base_link"/>
  </include>
  <include if="$(eval robots >= 2)" file="$(find fbet)/launch/include/explore_sim_vehicle.launch" pass_all_args="true">
    <arg name="ns" value="mav1"/>
    <arg name="robot_frame" value="mav1/base_link"/>
  </include>
  <include if="$(eval robots >= 3)" file="$(find fbet)/launch/include/explore_sim_vehicle.launch" pass_all_args="true">
    <arg name="ns" value="mav2"/>
    <arg name="robot_frame" value="mav2/base_link"/>
  </include>
  <include if="$(eval robots >= 4)" file="$(find fbet)/launch/include/explore_sim_vehicle.launch" pass_all_args="true">
    <arg name="ns" value="mav3"/>
    <arg name="robot_frame" value="mav3/base_link"/>
  </include>
  <node if="$(arg link)" pkg="fbet" type="fbet_link_sim" name="fbet_link_sim" output="screen">
    <param name="vehicles" value="$(eval ' '.join('mav%d' % k for k in range(robots)))"/>
    <param name="loss" value="$(arg link_loss)"/>
    <param name="latency_s" value="$(arg link_latency_s)"/>
    <param name="jitter_s" value="$(arg link_jitter_s)"/>
    <param name="bandwidth_kBps" value="$(arg link_bandwidth_kBps)"/>
    <param name="outages" value="$(arg link_outages)"/>
    <param name="seed" value="$(arg seed)"/>
  </node>
  <node pkg="fbet" type="sim_mav" name="sim_mav" output="screen" required="$(arg end_launch)">
    <param name="world" value="$(arg world_file)"/>
    <param name="strategy" value="$(arg strategy)"/>
    <param name="interface" value="$(arg interface)"/>
    <param name="output" value="$(arg camera_output)"/>
    <param name="width" value="$(arg width)"/>
    <param name="height" value="$(arg height)"/>
    <param name="rate_hz" value="$(arg rate_hz)"/>
    <param name="camera_max_range_m" value="$(arg camera_max_range_m)"/>
    <param name="time_limit_s" value="$(arg time_limit_s)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="noise_stddev_m" value="$(arg noise_stddev_m)"/>
    <param name="pose_drift_m" value="$(arg pose_drift_m)"/>
    <param name="pose_drift_z_m" value="$(arg pose_drift_z_m)"/>
    <param name="pose_drift_yaw_rad" value="$(arg pose_drift_yaw_rad)"/>
    <param name="pose_noise_m" value="$(arg pose_noise_m)"/>
    <param name="pose_noise_yaw_rad" value="$(arg pose_noise_yaw_rad)"/>
    <param name="max_speed_mps" value="$(arg max_speed_mps)"/>
    <param name="yaw_rate_radps" value="$(arg yaw_rate_radps)"/>
    <param name="radius_m" value="$(arg radius_m)"/>
    <param name="vertical_margin_m" value="$(arg vertical_margin_m)"/>
    <param name="plan_resolution_m" value="$(arg plan_resolution_m)"/>
    <param name="obstacle_sightings" value="$(arg obstacle_sightings)" unless="$(eval obstacle_sightings == '')"/>
    <param name="forget_detached_obstacles" value="$(arg forget_detached_obstacles)" unless="$(eval forget_detached_obstacles == '')"/>
    <param name="keep_way_in_view" value="$(arg keep_way_in_view)" unless="$(eval keep_way_in_view == '')"/>
    <param name="view_max_m" value="$(arg view_max_m)"/>
    <param name="lockstep" value="$(eval not realtime)"/>
    <param name="output_dir" value="$(arg output_dir)"/>
    <param name="robots" value="$(arg robots)"/>
    <param name="map_sharing" value="$(arg map_sharing)"/>
    <param name="link_faults" value="$(arg link)"/>
    <param name="claim_radius_m" value="$(arg claim_radius_m)" unless="$(eval claim_radius_m == '')"/>
    <remap from="map_updates" to="fbet_server/map_updates"/>
  </node>
</launch>
