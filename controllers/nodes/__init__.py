"""ROS 2 controller nodes: each wraps one plain law of `controllers` (no physics here)."""
