<library path="lib/libfbet_server_nodelet">
  <class name="fbet/MapServerNodelet" type="fbet::MapServerNodelet" base_class_type="nodelet::Nodelet">
    <description>fbet_server as a nodelet: the OctoMap with change tracking, neighbour and sphere services.</description>
  </class>
</library>
