<!-- fbet behind RGB-D SLAM, as in the paper: RGBDSLAM tracks the camera and publishes its tf
     (map -> camera frame); its cloud topic is remapped to fbet_server's cloud_in.
     Needs openni2_launch and rgbdslam (not in Debian: install them with your ROS distribution). -->
<launch>
  <arg name="camera" default="camera"/>
  <arg name="resolution" default="0.05"/>
  <arg name="robot_frame" default="$(arg camera)_link"/>
  <arg name="rviz" default="false"/>

  <include file="$(find openni2_launch)/launch/openni2.launch">
    <arg name="camera" value="$(arg camera)"/>
    <arg name="depth_registration" value="true"/>
  </include>
  <node pkg="rgbdslam" type="rgbdslam" name="rgbdslam" output="screen">
    <param name="config/topic_image_mono" value="/$(arg camera)/rgb/image_rect_color"/>
    <param name="config/topic_image_depth" value="/$(arg camera)/depth_registered/sw_registered/image_rect_raw"/>
    <param name="config/topic_points" value=""/>
    <param name="config/fixed_frame_name" value="map"/>
    <param name="config/send_clouds_rate" value="5"/>
  </node>
  <include file="$(find fbet)/launch/fbet.launch">
    <arg name="cloud_in" value="rgbdslam/batch_clouds"/>
    <arg name="resolution" value="$(arg resolution)"/>
    <arg name="robot_frame" value="$(arg robot_frame)"/>
    <arg name="max_range_m" value="4.0"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
</launch>
