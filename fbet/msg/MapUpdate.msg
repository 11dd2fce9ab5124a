# Published by fbet_server after every cloud it inserted, so that clients need not poll.
uint8 UNKNOWN=0
uint8 FREE=1
uint8 OCCUPIED=2

Header header           # stamp of the inserted cloud, frame_id of the map
uint32 revision         # increases by one with every insertion (and on reset/load)
uint32 changed_cells    # cells whose state (unknown/free/occupied) changed in this insertion
uint32 points_inserted  # points that made it into the map
uint32 points_dropped   # non-finite, filtered by z or range, or outside the octree
float32 insert_ms       # wall time of the insertion (transform, ray casting, update)
