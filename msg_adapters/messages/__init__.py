"""ROS messages without rclpy on the hot path: CDR encoders, the message definitions a bag
stores, and the node's state messages encoded once per tick."""
