"""Bags this tool did not write: ROS 2 ``.mcap`` files and rosbag2 folders with LaserScan + TF.

* :mod:`~youbot_logs.bag.source` — open a bag (``.mcap`` or ``metadata.yaml`` + splits), topics,
  messages decoded from the file's own schemas;
* :mod:`~youbot_logs.bag.tf` — a TF buffer: static + dynamic transforms, chain lookups with
  tf2's interpolation, no extrapolation beyond the transform timeout;
* :mod:`~youbot_logs.bag.remap` — offline re-mapping with known poses (TF or a pose topic),
  REP 117 ranges, the project's mapper;
* :mod:`~youbot_logs.bag.compare` — a re-made map against a bag's map topic or a map_server
  ground truth;
* :mod:`~youbot_logs.bag.mapfile` — maps as map_server YAML + PGM.

Pure library: no argparse, no terminal output, no rerun.
"""

from youbot_logs.bag.remap import PlacedScan, Placement, RayCounts, RemapOptions, RemapResult, remap
from youbot_logs.bag.source import Bag, BagMessage, BagTopic, open_bag
from youbot_logs.bag.tf import TfBuffer, Transform

__all__ = [
    "Bag",
    "BagMessage",
    "BagTopic",
    "PlacedScan",
    "Placement",
    "RayCounts",
    "RemapOptions",
    "RemapResult",
    "TfBuffer",
    "Transform",
    "open_bag",
    "remap",
]
