"""
MCAP recording, reading and replay in the rosbag2 ``ros2`` profile.

Importing this package does not import rclpy: the recorder lives in
:mod:`auv_smc_ros.bag.recorder` and :mod:`auv_smc_ros.bag.recorder_node`.
"""

from auv_smc_ros.bag.errors import (
    BagError, BagFormatError, BagWriteError, UnknownMessageType, UnknownTopic)
from auv_smc_ros.bag.reader import bag_info, BagInfo, BagMessage, deserialize, read_messages
from auv_smc_ros.bag.schema import (
    message_definition, qos_profiles_yaml, QosProfile, type_hash)
from auv_smc_ros.bag.writer import McapBagWriter

__all__ = [
    'BagError', 'BagFormatError', 'BagWriteError', 'UnknownMessageType', 'UnknownTopic',
    'bag_info', 'BagInfo', 'BagMessage', 'deserialize', 'read_messages', 'message_definition',
    'QosProfile', 'qos_profiles_yaml', 'type_hash', 'McapBagWriter']
