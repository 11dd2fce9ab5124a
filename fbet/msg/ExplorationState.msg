# fbet_frontier's exploration state (latched on ~state), published when it changes.
uint8 WAITING_FOR_MAP=0   # no known cell yet
uint8 EXPLORING=1
uint8 PAUSED=2            # ~pause, or ~autostart false: no goals until ~resume
uint8 RETURNING=3         # ~return_home: exploration complete, flying back to the start
uint8 COMPLETE=4          # no selectable frontier left (and back at the start with ~return_home)

Header header             # stamp: ROS time of the change
uint8 state
string reason             # why it changed
