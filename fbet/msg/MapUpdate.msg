# Published by fbet_server after every cloud it inserted (and after a reset), so that clients need
# not poll. The cloud counters run from the server's start; every cloud received is inserted or
# skipped for one reason: received = inserted + bad_layout + no_transform + overtaken + failed
# (+ the one being inserted). The frame_ counters count the same for the inserted cloud's frame
# alone (a vehicle's sensor, when several map together); the first max_cloud_frames frames are
# counted apart, later ones share one count.
uint8 UNKNOWN=0
uint8 FREE=1
uint8 OCCUPIED=2

Header header               # stamp of the inserted cloud, frame_id of the map
uint32 revision             # increases by one with every insertion (and on reset/load)
uint32 changed_cells        # cells whose state (unknown/free/occupied) changed in this insertion
uint32 points_inserted      # points that made it into the map
uint32 points_dropped       # non-finite, filtered by z or range, or outside the octree
float32 insert_ms           # wall time of the insertion (transform, ray casting, update)
uint64 clouds_received      # clouds that arrived on cloud_in
uint64 clouds_inserted
uint64 clouds_bad_layout    # skipped: fields, steps or data length that cannot be read
uint64 clouds_no_transform  # skipped: no tf to the map frame at the cloud's stamp in time
uint64 clouds_overtaken     # skipped: a newer cloud arrived before this one was taken
uint64 clouds_failed        # skipped: the insertion itself failed (out of memory)
string cloud_frame_id       # frame of the inserted cloud, without a leading slash
uint64 frame_clouds_received
uint64 frame_clouds_inserted
uint64 frame_clouds_skipped # for any of the reasons above
# Map sharing (~vehicle_id set): scans of the other vehicles, from their start.
# scans_received = scans_inserted + scans_refused (+ the one being inserted); a scan missed and
# no longer in its sender's history is lost for good, and the cells this map does not know are
# then filled from the sender's map (maps_merged).
string scan_vehicle         # this update inserted a scan of this vehicle (empty: a cloud of its own)
uint64 scans_received       # on shared_scans and from the senders' get_scans
uint64 scans_inserted
uint64 scans_refused        # malformed, another resolution or max_range, replayed, too large, ...
uint64 scans_lost           # missed, and gone from the sender's history (or its epoch ended)
uint64 scans_missing        # missed, being asked for
uint64 maps_merged          # the senders' maps merged in (~get_map) for scans lost for good
