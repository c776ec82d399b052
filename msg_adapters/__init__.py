"""ROS-facing code: conversions between the clutch_sim model and ROS 2 messages,
and the thin node and tools built on them."""
