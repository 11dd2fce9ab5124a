# What one cloud added to a vehicle's map, shared with the other vehicles' fbet_servers
# (~vehicle_id set): the sensor origin and the distinct end cells of the cloud's points, split at
# sensor_model/max_range. Each cell is its key relative to the origin's, sorted, written as LEB128
# steps (fbet's scan_codec): one to three bytes a cell. A receiving server inserts it through the
# same update as its own clouds, so scans applied in the same order give maps equal leaf by leaf.
Header header              # stamp of the cloud; frame_id: the map frame
string vehicle             # the sender's ~vehicle_id
uint32 epoch               # the sender's numbering: new at every start of its fbet_server
uint64 seq                 # 1, 2, 3, ... within an epoch, one per cloud the sender inserted
float64 resolution         # m; must equal the receiver's
float64 max_range          # the sender's sensor_model/max_range, m; must equal the receiver's
geometry_msgs/Point origin # sensor origin, m, map frame (float32 values, as the sender cast its rays)
uint32 hit_cells           # cells within max_range: occupied, the rays to them free
uint32 miss_cells          # cells beyond it: their rays clear free space up to max_range
uint8[] hits
uint8[] misses
string repair_service      # the sender's fbet/GetScans service, for scans a receiver missed
