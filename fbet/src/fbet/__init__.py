"""fbet: 3D frontier-based exploration for MAVs. core/ holds the algorithms and decisions without
ROS; rospy and messages are used only by nodes/ (fbet_frontier's ROS side), the node modules of
sim/ (sim_mav, sensor_nodes, mapping_demo) and the benchmarks in bench/."""
