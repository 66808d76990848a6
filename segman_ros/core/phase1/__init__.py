"""Phase I: hybrid manipulation of the goal object with adaptive subgoal selection.

* ``phase_one``: ``PhaseOne``, the orchestration of one run (object path, pick, Alg. 1 over the
  path, resampling, a different path, escapes);
* ``subgoals``: Alg. 1 itself (``adaptive_subgoals``);
* ``object_path``: the auxiliary path (the goal object as the agent) and the temporary blocker;
* ``approach``: the agent's path to a contact, and the pick (contact configuration + approach);
* ``contacts``: the contact ring, outward normals, backing off a contact, reach maps, the choice
  of contacts for a carry;
* ``carries``: the segment optimizer of a configuration, rigid and straight carries, where a
  re-grasp starts;
* ``paths``: small polyline helpers.
"""
from .carries import segment_optimizer
from .contacts import contact_ring
from .phase_one import PhaseOne, PhaseOneResult
from .subgoals import SubgoalOutcome, adaptive_subgoals

__all__ = ["PhaseOne", "PhaseOneResult", "SubgoalOutcome", "adaptive_subgoals", "contact_ring",
           "segment_optimizer"]
