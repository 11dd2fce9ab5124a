"""fbet: 3D frontier-based exploration for MAVs (pure-Python parts; no rospy outside node modules)."""
