# Published by fbet_frontier after every update: sizes and per-stage wall times.
Header header               # stamp of the map update (cloud) this update is based on
uint32 changed_cells        # state changes fetched from fbet_server
uint32 checked_cells        # cells whose neighbours were fetched
uint32 frontier_cells       # frontier cells after the update
uint32 new_frontier_cells   # frontier cells new in this update
uint32 candidates           # clusters evaluated
float32 fetch_ms            # get_changes round trip and decoding
float32 frontier_ms         # incremental frontier update (with the get_neighbors round trip)
float32 clustering_ms
float32 evaluation_ms       # Eq. (1) (with the get_sphere_stats round trip) and goal choice
float32 publish_ms
bool has_goal               # this update's decision, for lockstep simulation (also on ~goal)
geometry_msgs/Pose goal
bool complete               # exploration complete (also on ~exploration_complete)
float32 pose_age_s          # how much older the robot's pose (P_O) is than the map's newest cloud: above
                            # ~max_pose_age_s (and NaN without any pose) this update decided nothing
uint8 state                 # ExplorationState's state after this update (also on ~state)
