"""Phase II (obstacle removal) failure classes of generated scenes without slack, each a small
scene planned and checked: the agent starts wedged in a pocket of boxes and the floor exactly as
high as itself (clutter_0005, clutter_0020: the search found no reachable obstacle and planted
subsets until the deadline, so the contact-tight retry never ran), and in a pocket of boxes
alone exactly as wide as itself (clutter_0010: a smaller agent does not open it, since the
retry grows the movable objects by as much); a grid maze of agent-wide corridors whose
boxes are 5 cm narrower than them (grid_0002: no LOG cell centre lay on a corridor's centre
line, so no placement was ever sampled); a box stacked against another in a door (rooms_0008:
every carry of it started closer to the other than the optimizer's margin and failed); a goal
region against a wall behind agent-wide doors (rooms_0003: the object grown by the contact-tight
retry cannot stand on its centre, and phase II aimed at the centre only); a box 5 cm narrower
than the agent-wide corridors at their junction (maze_0016: the carried pair had no node on the
2 cm pair grid)."""
from planning import delivered as _solved

from segman_ros.core.scene import scene_from_dict


def _box(oid, x, y, side):
    return {"id": oid, "x": x, "y": y, "size": [side, side]}


def _scene(name, agent, objects, goal):
    return scene_from_dict({
        "name": name, "bounds": {"x_min": 0.0, "x_max": 3.0, "y_min": 0.0, "y_max": 2.0},
        "agent": {"x": agent[0], "y": agent[1], "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": goal[0], "y": goal[1], "size": [0.35, 0.35]}, "walls": [], "objects": objects,
        "relocatable": [o["id"] for o in objects if o["id"] != "obj"]})



def test_agent_wedged_between_the_floor_and_boxes_among_many_obstacles():
    # The agent touches the floor, box a (left) and box b (above, resting on a); box c leaves no
    # way out to the right. Twelve more boxes far away make the subsets countless: the search
    # used to test them until the deadline (20 s here) without a reachable obstacle.
    far = [_box(f"s{i}{j}", 0.25 + 0.35 * i, 1.0 + 0.375 * j, 0.15) for i in range(4) for j in range(3)]
    scene = _scene("floor_pocket", (1.0, 0.2),
                   [_box("obj", 2.2, 1.2, 0.3), _box("a", 0.6, 0.2, 0.4), _box("b", 0.9, 0.6, 0.4),
                    _box("c", 1.4, 0.2, 0.3)] + far, (2.6, 1.6))
    plan = _solved(scene, time_limit=20)
    assert plan.steps[0].object_id != "obj"   # a box is moved out of the way first


def test_agent_wedged_in_a_pocket_of_boxes_as_wide_as_itself():
    # Boxes l and r touch the agent on both sides, t is above and the goal object below: the
    # agent reaches the object only in contact with l.
    scene = _scene("box_pocket", (1.0, 1.0),
                   [_box("obj", 1.0, 0.6, 0.3), _box("l", 0.6, 1.0, 0.4), _box("r", 1.4, 1.2, 0.4),
                    _box("t", 1.0, 1.4, 0.2)], (2.5, 1.5))
    _solved(scene)


GRID_0002 = [".#O..G.#.",   # 0.4 m cells, top row first: walls '#'
             ".#.#.#.#.",
             ".........",
             ".###.#.#.",
             "......#..",
             ".#.#.#1#.",
             ".#...#...",
             ".#.###A#.",
             "..#...2.."]


def test_grid_maze_whose_boxes_fit_its_corridors_only_on_their_centre_lines():
    n = len(GRID_0002)
    walls = [{"id": f"w{i}_{j}", "x": 0.2 + 0.4 * i, "y": 0.2 + 0.4 * (n - 1 - j), "size": [0.4, 0.4]}
             for j, row in enumerate(GRID_0002) for i, ch in enumerate(row) if ch == "#"]
    scene = scene_from_dict({
        "name": "grid_0002", "bounds": {"x_min": 0.0, "x_max": 3.6, "y_min": 0.0, "y_max": 3.6},
        "agent": {"x": 2.6, "y": 0.6, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 2.2, "y": 3.35, "size": [0.24, 0.24]}, "walls": walls,
        "objects": [_box("obj", 1.1, 3.35, 0.3), _box("box1", 2.6, 1.2, 0.3), _box("box2", 2.6, 0.2, 0.3)],
        "relocatable": ["box1", "box2"]})
    plan = _solved(scene)
    assert plan.steps[0].object_id == "box1"   # out of the corridor the goal object is carried down


def test_box_stacked_against_another_in_a_door():
    # box1 fills the 0.5 m door, box2 rests on it: box1 can be grasped only once box2 has been
    # lifted off it; the goal object then goes through the door.
    scene = scene_from_dict({
        "name": "stacked", "bounds": {"x_min": 0.0, "x_max": 3.0, "y_min": 0.0, "y_max": 3.0},
        "agent": {"x": 2.4, "y": 1.9, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 1.5, "y": 0.7, "size": [0.35, 0.35]},
        "walls": [{"id": "left", "x": 0.625, "y": 1.5, "size": [1.25, 0.1]},
                  {"id": "right", "x": 2.375, "y": 1.5, "size": [1.25, 0.1]}],
        "objects": [_box("obj", 2.4, 2.4, 0.3), _box("box1", 1.5, 1.5, 0.3), _box("box2", 1.5, 1.8, 0.3)],
        "relocatable": ["box1", "box2"]})
    plan = _solved(scene)
    assert [s.object_id for s in plan.steps[:2]] == ["box2", "box1"]


def _maze(rows, cell=0.4):
    n = len(rows)
    return [{"id": f"w{i}_{j}", "x": cell * (i + 0.5), "y": cell * (n - j - 0.5), "size": [cell, cell]}
            for j, row in enumerate(rows) for i, ch in enumerate(row) if ch == "#"]


def test_box_at_a_junction_of_agent_wide_corridors():
    walls = _maze(["G####", ".....", "O####", ".....", "##.##", ".#.#.", ".#.#.", ".#.#.", "A#.##", "..1.."])
    scene = scene_from_dict({
        "name": "junction", "bounds": {"x_min": 0.0, "x_max": 2.0, "y_min": 0.0, "y_max": 4.0},
        "agent": {"x": 0.2, "y": 0.7, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 0.2, "y": 3.8, "size": [0.24, 0.24]}, "walls": walls,
        "objects": [{"id": "obj", "x": 0.2, "y": 2.9, "size": [0.36, 0.18]}, _box("box1", 1.0, 0.2, 0.3)],
        "relocatable": ["box1"]})
    plan = _solved(scene)
    assert plan.steps[0].object_id == "box1"


ROOMS_0003_WALLS = [  # x, y, size x, size y: 3 x 3 rooms, 0.4 m doors
    (1.65, 0.55, 0.1, 1.1), (1.65, 1.9, 0.1, 0.8), (1.65, 3.3, 0.1, 1.2), (1.65, 4.65, 0.1, 0.7),
    (3.35, 0.25, 0.1, 0.5), (3.35, 1.7, 0.1, 1.6), (3.35, 3.95, 0.1, 2.1), (0.35, 1.65, 0.7, 0.1),
    (1.35, 1.65, 0.5, 0.1), (2.5, 1.65, 1.6, 0.1), (3.5, 1.65, 0.2, 0.1), (4.5, 1.65, 1.0, 0.1),
    (0.45, 3.35, 0.9, 0.1), (1.45, 3.35, 0.3, 0.1), (2.15, 3.35, 0.9, 0.1), (3.15, 3.35, 0.3, 0.1),
    (4.0, 3.35, 1.2, 0.1)]


def test_goal_region_against_a_wall_behind_agent_wide_doors():
    # The goal region's centre leaves the object touching the wall at x = 1.6.
    scene = scene_from_dict({
        "name": "rooms_0003", "bounds": {"x_min": 0.0, "x_max": 5.0, "y_min": 0.0, "y_max": 5.0},
        "agent": {"x": 3.8, "y": 1.2, "radius": 0.2}, "goal_object": "obj",
        "goal": {"x": 1.45, "y": 4.7, "size": [0.35, 0.35]},
        "walls": [{"id": f"w{k}", "x": x, "y": y, "size": [sx, sy]}
                  for k, (x, y, sx, sy) in enumerate(ROOMS_0003_WALLS)],
        "objects": [_box("obj", 3.05, 4.6, 0.3), _box("box1", 1.9, 4.1, 0.3), _box("box2", 1.6, 1.3, 0.3),
                    _box("box3", 1.1, 3.1, 0.3)],
        "relocatable": ["box1", "box2", "box3"]})
    _solved(scene)
