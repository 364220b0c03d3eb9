"""The message records, one module per ROS package: ``nav_msgs.OccupancyGrid``,
``geometry_msgs.PoseStamped``, ... (:mod:`youbot_logs.log.messages` re-exports them all)."""
