# A region that a vehicle blacklisted (a goal it made no progress towards for goal_timeout_s, or
# one its navigation aborted or rejected), shared with the other vehicles exploring the same map
# (fbet_frontier's ~team_blacklist_topic), so that they do not try it again each.
Header header              # frame_id: the map frame
string vehicle             # the sender's robot_frame, one per vehicle
geometry_msgs/Point center # m
float64 radius             # m, in (0, max_blacklist_radius_m]
int32 retries              # how often it is lifted for another try when nothing else is left
