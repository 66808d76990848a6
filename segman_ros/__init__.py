"""segman_ros: the SeGMan sequential manipulation planner as a ROS 2 node.

Sub-packages:
  core  -- the pure planning core (scene model, geometry, planners); never imports rclpy.
  ros   -- the thin rclpy layer: node, message conversions, bags.
  cli   -- the ``segman`` command, one verb per module.
"""

from .version import package_version as _package_version

__version__ = _package_version()  # package metadata (setup.py reads package.xml)
