"""Recording runs: a rosbag2 bag writer with MCAP storage and the Foxglove scene of the tether.

No ROS imports here: the node that feeds them is ``tether_sim.nodes.record``.
"""

from .bag import (
    DEFAULT_CHUNK_SIZE,
    BagError,
    BagExistsError,
    BagNameError,
    BagSummary,
    BagWriter,
    ProtobufTopic,
    RosTopic,
    default_bag_name,
    qos_profile_dict,
    validate_bag_name,
)

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "BagError",
    "BagExistsError",
    "BagNameError",
    "BagSummary",
    "BagWriter",
    "ProtobufTopic",
    "RosTopic",
    "default_bag_name",
    "qos_profile_dict",
    "validate_bag_name",
]
