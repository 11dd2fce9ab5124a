# A vehicle's current goal, shared with the other vehicles exploring the same map (fbet_frontier's
# ~team_goals_topic): when it changes and at least every claim_timeout_s / 2 while it stands.
Header header              # frame_id: the map frame
string vehicle             # the sender's robot_frame, one per vehicle
bool has_goal              # false: no goal (paused, complete, waiting): the vehicle claims nothing
geometry_msgs/Point goal
