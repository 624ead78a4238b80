"""The MCAP recorder, reader and repair tool: rosbag2 (Jazzy) bags that ros2 bag, rosbags and Foxglove read.

Layers, bottom up: ``schema`` (message definitions and type hashes), ``qos`` and ``metadata``
(rosbag2's QoS and ``BagMetadata`` forms), then ``writer``, ``reader`` and ``repair``.
"""

from flutter_ros.bag.errors import BagError, BagReaderError, BagRepairError, BagWriterError, SchemaError
from flutter_ros.bag.reader import BagInfo, BagReader, bag_info, iter_messages
from flutter_ros.bag.repair import RepairReport, find_unfinished_bags, repair_bag
from flutter_ros.bag.writer import BagWriter

__all__ = [
    "BagError",
    "BagInfo",
    "BagReader",
    "BagReaderError",
    "BagRepairError",
    "BagWriter",
    "BagWriterError",
    "RepairReport",
    "SchemaError",
    "bag_info",
    "find_unfinished_bags",
    "iter_messages",
    "repair_bag",
]
