"""rosbag2 (ROS 2 Jazzy, MCAP storage) bag writing and crash recovery.

Pure Python (zstandard, yaml; ``mcap`` for reading): no rclpy or ROS message
imports. Messages come in already serialised as CDR; schemas come from
``msg_adapters.messages.definitions``.
"""

from clutch_sim.bag.errors import BagError
from clutch_sim.bag.metadata import qos_profile
from clutch_sim.bag.recover import RecoveryReport, recover
from clutch_sim.bag.writer import BagWriter

__all__ = ["BagError", "BagWriter", "RecoveryReport", "qos_profile", "recover"]
