"""QoS of the node's topics, services and action.

* ``LATCHED`` (scene, trajectory, markers, worker state): late joiners get the last one.
* ``REQUESTS`` (the plan service and the action's goal, cancel and result services): rclpy's
  default keeps only 10 requests (and 10 responses) per service; a burst of more simultaneous
  clients lost requests before they reached the node's callback. ``REQUEST_DEPTH`` requests
  wait in the DDS reader until a callback takes them, and as many responses are kept until each
  client has acknowledged its own; beyond that many at the same instant the oldest unanswered
  requests are dropped by DDS (their clients time out).
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

REQUEST_DEPTH = 256  # simultaneous requests held per service (README, "Reliability")
REQUESTS = QoSProfile(depth=REQUEST_DEPTH, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
