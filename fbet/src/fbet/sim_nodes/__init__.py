"""The simulation's ROS nodes: sim_mav, sim_camera and tum_player (sensor_nodes), mapping_demo.
The simulation itself (worlds, camera, planner, vehicle, report) is fbet.sim, without ROS."""
