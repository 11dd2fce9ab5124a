"""fbet: 3D frontier-based exploration for MAVs. core/ (the algorithms and decisions) and sim/ (the
simulation) hold no ROS; rospy and messages are used only by nodes/ (fbet_frontier's ROS side),
sim_nodes/ (the simulation's nodes) and the benchmarks in bench/."""
