cmake_minimum_required(VERSION 3.10)
project(fbet)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 14)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(catkin REQUIRED COMPONENTS
  roscpp rospy std_msgs std_srvs sensor_msgs geometry_msgs visualization_msgs nav_msgs diagnostic_updater
  nodelet pluginlib
  tf2 tf2_ros tf2_eigen message_filters message_generation dynamic_reconfigure)
find_package(octomap REQUIRED)
find_package(Eigen3 REQUIRED)

catkin_python_setup()

add_message_files(FILES MapUpdate.msg FrontierStats.msg ExplorationState.msg TeamGoal.msg TeamBlacklist.msg SharedScan.msg)
add_service_files(FILES GetChanges.srv GetNeighbors.srv GetSphereStats.srv SaveMap.srv BlacklistRegion.srv GetScans.srv GetMap.srv)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)
generate_dynamic_reconfigure_options(cfg/Frontier.cfg)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES fbet_map fbet_server_ros fbet_server_nodelet
  CATKIN_DEPENDS roscpp std_msgs geometry_msgs sensor_msgs message_runtime dynamic_reconfigure
  DEPENDS OCTOMAP)

include_directories(include ${catkin_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR})

# ROS-free map library.
add_library(fbet_map src/exploration_map.cpp src/scan_codec.cpp src/scan_peers.cpp)
target_link_libraries(fbet_map ${OCTOMAP_LIBRARIES})

# The node and the nodelet: thin adapters over the library, sharing the ROS side.
add_library(fbet_server_ros src/map_server.cpp src/map_server_sharing.cpp src/cloud_reader.cpp)
target_link_libraries(fbet_server_ros fbet_map ${catkin_LIBRARIES})
add_dependencies(fbet_server_ros ${PROJECT_NAME}_generate_messages_cpp ${catkin_EXPORTED_TARGETS})
add_executable(fbet_server src/fbet_server_node.cpp)
target_link_libraries(fbet_server fbet_server_ros)
add_library(fbet_server_nodelet src/map_server_nodelet.cpp)
target_link_libraries(fbet_server_nodelet fbet_server_ros)

# Benchmark of insertion, queries and memory on recorded frames (see benchmark/).
add_executable(fbet_map_benchmark benchmark/map_benchmark.cpp)
target_link_libraries(fbet_map_benchmark fbet_map)
add_executable(fbet_grid_to_bt benchmark/grid_to_bt.cpp)
target_link_libraries(fbet_grid_to_bt ${OCTOMAP_LIBRARIES})
add_executable(fbet_boxes_to_bt benchmark/boxes_to_bt.cpp)
target_link_libraries(fbet_boxes_to_bt ${OCTOMAP_LIBRARIES})

catkin_install_python(PROGRAMS
  scripts/sim_camera scripts/tum_player scripts/mapping_demo scripts/map_benchmark scripts/fbet_frontier
  scripts/frontier_benchmark scripts/realtime_benchmark scripts/rebuild_benchmark scripts/sim_mav scripts/generate_world
  scripts/family_benchmark scripts/team_benchmark scripts/planner_benchmark scripts/fbet_link_sim
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(TARGETS fbet_map fbet_server_ros fbet_server fbet_server_nodelet fbet_map_benchmark fbet_grid_to_bt
  fbet_boxes_to_bt
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/fbet/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY launch rviz worlds DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  catkin_add_gtest(test_exploration_map test/test_exploration_map.cpp)
  target_link_libraries(test_exploration_map fbet_map)
  catkin_add_gtest(test_scan_peers test/test_scan_peers.cpp)
  target_link_libraries(test_scan_peers fbet_map)
  catkin_add_gtest(test_cloud_reader test/test_cloud_reader.cpp src/cloud_reader.cpp)
  target_link_libraries(test_cloud_reader ${OCTOMAP_LIBRARIES})
  add_dependencies(test_cloud_reader ${catkin_EXPORTED_TARGETS})

  add_rostest(test/sim_mapping.test)
  add_rostest(test/sim_mapping_nodelet.test)
  add_rostest(test/tum_mapping.test)
  add_rostest(test/team_frontier.test)
  add_rostest(test/team_sim.test)
  add_rostest(test/scan_sharing.test)
  add_rostest(test/team_sharing.test)
  add_rostest(test/sim_frontier.test)
  add_rostest(test/sim_frontier_free_neighbor.test)
  add_rostest(test/explore_sim.test)
  add_rostest(test/rviz.test)
  add_rostest(test/hardening.test)
  add_rostest(test/frontier_faults.test)
  add_rostest(test/server_restart.test)
  add_rostest(test/navigation_action.test)
  add_rostest(test/explore_control.test)
  add_rostest(test/robot_launch.test)
  add_rostest(test/launch_files.test)
  add_rostest(test/claims.test)
  add_rostest(test/large_map.test)

  # Each launch file here (launch/include through the files that include it); launch/examples name
  # driver and SLAM packages fbet does not depend on,
  # test/python/test_example_launch_files.py checks those.
  find_package(roslaunch REQUIRED)
  file(GLOB launch_files launch/*.launch)
  foreach(launch_file ${launch_files})
    roslaunch_add_file_check(${launch_file} USE_TEST_DEPENDENCIES)
  endforeach()
endif()
