# usage: .venv/bin/python benchmarks/classify_generated_failures.py out/gen_bench/*.json  (bench --scenes records)
"""For every failed run: does the scene fail without its movable boxes too (walls alone), and
does the goal object's disc-inflated footprint fit at the goal centre?"""
import dataclasses
import json
import sys

from segman_ros.core import planner
from segman_ros.core.errors import PlanningError
from segman_ros.core.scene import load_scene

out = []
for jf in sys.argv[1:]:
    for r in json.load(open(jf)):
        if r["success"] or r.get("family") == "warehouse":
            continue
        s = load_scene(r["task"])
        g = s.goal
        body = s.object(s.goal_object)
        # distance from the goal centre to walls and bounds (disc of the agent's radius there?)
        from segman_ros.core.geometry import disc_box_signed_distance
        d = min([disc_box_signed_distance(g.x, g.y, s.agent.radius, b) for w in s.walls for b in w.world_boxes()] + [
                 g.x - s.bounds.x_min - s.agent.radius, s.bounds.x_max - g.x - s.agent.radius,
                 g.y - s.bounds.y_min - s.agent.radius, s.bounds.y_max - g.y - s.agent.radius])
        sc = dataclasses.replace(s, objects=(body,), relocatable=())
        try:
            planner.plan(sc, seed=0, time_limit=10)
            nob = "solved"
        except PlanningError as e:
            nob = e.message.split(";")[0][:90]
        rec = {"task": r["task"], "failure": r["failure"][:100], "no_boxes": nob,
               "disc_at_goal_centre_clearance": round(d, 4)}
        out.append(rec)
        print(json.dumps(rec), flush=True)
print(json.dumps({"classified": len(out)}))
