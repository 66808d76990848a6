"""Convert the 15 benchmark task descriptions (../shared/scenes) into config/scenes/<name>.yaml.

Run once by a developer (python tools/convert_scenes.py SRC_DIR); the results are committed.
Composite objects (entries with ``part_of``) become ``parts`` of their parent, with offsets in
the parent's frame; names in the original ``planner_obs_list`` that the scene lacks are dropped,
and a facts file without ``planner_obs_list`` makes every object but the goal object relocatable
(the scene schema's default).
"""
import math
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from segman_ros.core.scene import dump_scene, scene_from_dict  # noqa: E402


def relocatable_ids(src: dict, ids: list, goal_object: str) -> list:
    """The relocatable ids of a facts file: its ``planner_obs_list`` (names the scene lacks
    dropped, the goal object never), or, without one, every object but the goal object."""
    listed = src.get("planner_obs_list")
    if listed is None:
        return [o for o in ids if o != goal_object]
    return [o for o in listed if o in ids and o != goal_object]


def convert(src: dict, name: str) -> dict:
    b = src["bounds"]
    movables = src.get("movables") or []
    parents = [m for m in movables if not m.get("part_of")]
    objects = [{"id": src["goal_object"]["name"], "x": src["goal_object"]["x"],
                "y": src["goal_object"]["y"], "yaw_deg": src["goal_object"].get("yaw", 0.0),
                "size": list(src["goal_object"]["size"])}]
    for p in parents:
        parts = [m for m in movables if m.get("part_of") == p["name"]]
        entry = {"id": p["name"], "x": p["x"], "y": p["y"], "yaw_deg": p.get("yaw", 0.0)}
        if parts:
            yaw = math.radians(p.get("yaw", 0.0))
            c, s = math.cos(yaw), math.sin(yaw)
            entry["parts"] = [{"x": 0.0, "y": 0.0, "size": list(p["size"])}]
            for q in parts:
                dx, dy = q["x"] - p["x"], q["y"] - p["y"]
                entry["parts"].append({"x": round(c * dx + s * dy, 9), "y": round(-s * dx + c * dy, 9),
                                       "yaw_deg": q.get("yaw", 0.0) - p.get("yaw", 0.0),
                                       "size": list(q["size"])})
        else:
            entry["size"] = list(p["size"])
        objects.append(entry)
    data = {
        "name": name,
        "title": src["name"],
        "bounds": {"x_min": b["xmin"], "x_max": b["xmax"], "y_min": b["ymin"], "y_max": b["ymax"]},
        "agent": {"x": src["agent"]["x"], "y": src["agent"]["y"], "radius": src["agent"]["radius"]},
        "goal_object": src["goal_object"]["name"],
        "goal": {"x": src["goal"]["x"], "y": src["goal"]["y"], "size": list(src["goal"]["size"])},
        "relocatable": relocatable_ids(src, [o["id"] for o in objects], src["goal_object"]["name"]),
        "walls": [{"id": w["name"], "x": w["x"], "y": w["y"], "yaw_deg": w.get("yaw", 0.0),
                   "size": list(w["size"])} for w in src["walls"]],
        "objects": objects,
    }
    return data


def main(src_dir: str, out_dir: str) -> None:
    for path in sorted(Path(src_dir).glob("*.yaml")):
        src = yaml.safe_load(path.read_text())
        scene = scene_from_dict(convert(src, path.stem))  # validates
        header = (f"# {scene.title}: task '{path.stem}' of the SeGMan paper's Table I.\n"
                  f"# Geometry from the authors' scene file {src['source']['path']} "
                  f"(commit {src['source']['commit']}); schema in README.md, 'Scene files'.\n")
        Path(out_dir, f"{path.stem}.yaml").write_text(header + dump_scene(scene))
        print(f"{path.stem}: {len(scene.walls)} walls, {len(scene.objects)} objects")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "../shared/scenes",
         sys.argv[2] if len(sys.argv) > 2 else "config/scenes")
