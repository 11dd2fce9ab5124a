<!-- fbet_server alone: fuses the cloud topic `cloud_in` into the OctoMap (needs tf from the cloud's
     frame to frame_id). -->
<launch>
  <arg name="cloud_in" default="cloud_in" doc="input PointCloud2 topic"/>
  <arg name="resolution" default="0.05" doc="cell edge, m"/>
  <arg name="frame_id" default="map" doc="fixed frame of the map"/>
  <arg name="max_range_m" default="5.0" doc="sensor_model/max_range, m"/>
  <arg name="map_file" default="" doc=".bt map loaded at start"/>
  <arg name="manager" default="" doc="a nodelet manager to load fbet_server into (a camera driver's); empty: a node of its own"/>
  <arg name="rviz" default="false"/>
  <arg name="vehicle_id" default="" doc="map sharing: this vehicle's name in the scans it shares (empty: no sharing)"/>
  <arg name="scans_out" default="fbet_server/scans" doc="map sharing: where its scans go (/team_scans: one topic all vehicles share)"/>
  <arg name="shared_scans" default="shared_scans" doc="map sharing: where the other vehicles' scans come from"/>

  <!-- One node name either way: the same private parameters, topics and services. -->
  <node pkg="fbet" type="fbet_server" name="fbet_server" output="screen" if="$(eval manager == '')">
    <param name="resolution" value="$(arg resolution)"/>
    <param name="vehicle_id" value="$(arg vehicle_id)"/>
    <remap from="fbet_server/scans" to="$(arg scans_out)"/>
    <remap from="shared_scans" to="$(arg shared_scans)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="sensor_model/max_range" value="$(arg max_range_m)"/>
    <param name="map_file" value="$(arg map_file)"/>
    <remap from="cloud_in" to="$(arg cloud_in)"/>
  </node>
  <node pkg="nodelet" type="nodelet" name="fbet_server" output="screen" unless="$(eval manager == '')"
        args="load fbet/MapServerNodelet $(arg manager)">
    <param name="resolution" value="$(arg resolution)"/>
    <param name="vehicle_id" value="$(arg vehicle_id)"/>
    <remap from="fbet_server/scans" to="$(arg scans_out)"/>
    <remap from="shared_scans" to="$(arg shared_scans)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="sensor_model/max_range" value="$(arg max_range_m)"/>
    <param name="map_file" value="$(arg map_file)"/>
    <remap from="cloud_in" to="$(arg cloud_in)"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find fbet)/rviz/fbet.rviz"/>
</launch>
