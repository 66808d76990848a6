"""Property-based requests through the live service: valid and broken scenes and requests each end
in a plan or a documented error code with a message, within the time limit; the node keeps serving."""
import math
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytestmark = pytest.mark.ros  # needs segman_msgs / ROS; never skipped (conftest.py)

from rosgraph import running_node  # noqa: E402

from segman_ros.core.errors import ErrorCode  # noqa: E402
from segman_ros.core.scene import load_builtin_scene  # noqa: E402
from segman_ros.ros import conversions  # noqa: E402

CASES = {"count": 0, "codes": {}}
MARGIN = 3.0  # s beyond the time limit: worker kill grace, scene conversion, the round trip

nums = st.one_of(st.floats(-2.5, 2.5, allow_nan=False), st.sampled_from(
    [0.0, 1e-12, -1e-12, 1e9, -1e9, 1e308, math.nan, math.inf, -math.inf]))
sizes = st.one_of(st.floats(0.01, 1.5), st.sampled_from([0.0, -0.3, 1e-9, 1e9, math.nan, math.inf]))
names = st.one_of(st.sampled_from(["obj", "obj1", "", " ", "w", "ü/ß", "x" * 500, "a b", "\t"]),
                  st.text(max_size=6))


@st.composite
def bodies(draw, ids=names):
    from segman_msgs.msg import Body, Box
    body = Body(id=draw(ids))
    body.pose.x, body.pose.y, body.pose.theta = draw(nums), draw(nums), draw(st.sampled_from([0.0, 0.5, math.nan]))
    for _ in range(draw(st.integers(0, 3))):
        box = Box(size_x=draw(sizes), size_y=draw(sizes))
        box.pose.x, box.pose.y = draw(st.sampled_from([0.0, 0.1, -0.2])), draw(st.sampled_from([0.0, 0.15]))
        body.boxes.append(box)
    return body


@st.composite
def requests(draw):
    fields = {"seed": draw(st.integers(-3, 2**31)), "time_limit": draw(st.sampled_from([0.3, 0.6, 1.0]))}
    kind = draw(st.sampled_from(["builtin", "bad_name", "inline_mutated", "inline_random"]))
    if kind == "builtin":
        fields["scene_name"] = draw(st.sampled_from(["corner", "two_blocks", "lock", "maze_hard"]))
    elif kind == "bad_name":
        fields["scene_name"] = draw(st.sampled_from(["nope", "../corner", ".", "corner.yaml", "ü"]))
    else:
        msg = conversions.scene_to_msg(load_builtin_scene(draw(st.sampled_from(["corner", "two_blocks", "lock"]))))
        if kind == "inline_mutated":
            for _ in range(draw(st.integers(1, 3))):
                what = draw(st.sampled_from(["agent", "radius", "object", "wall", "goal", "dup", "goal_id"]))
                if what == "agent":
                    msg.agent.pose.x, msg.agent.pose.y = draw(nums), draw(nums)
                elif what == "radius":
                    msg.agent.radius = draw(sizes)
                elif what == "object":
                    msg.objects[draw(st.integers(0, len(msg.objects) - 1))] = draw(bodies())
                elif what == "wall":
                    msg.walls.append(draw(bodies()))
                elif what == "goal":
                    msg.goal.pose.x, msg.goal.size_x = draw(nums), draw(sizes)
                elif what == "dup":
                    msg.objects.append(msg.objects[0])
                else:
                    msg.goal_object_id = draw(names)
        else:
            msg.objects = draw(st.lists(bodies(), max_size=6))
            msg.relocatable_ids = draw(st.lists(names, max_size=3))
        fields["use_inline_scene"] = True
        fields["scene"] = msg
    if draw(st.booleans()):
        fields["goal_object_id"] = draw(names)
    if draw(st.integers(0, 3)) == 0:
        from diagnostic_msgs.msg import KeyValue
        fields["overrides"] = [KeyValue(key=draw(st.sampled_from(["alpha", "seed", "nope", "rrt_step_sizes", ""])),
                                        value=draw(st.sampled_from(["0.5", "-1", "nan", "[]", "x", "1e400"])))]
    return fields


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    try:
        with running_node(tmp_path_factory.mktemp("fuzz") / "bags", record=False) as (client, proc, _):
            yield client, proc
    finally:
        print(f"\nservice fuzz: {CASES['count']} cases, by code {CASES['codes']}")


DOCUMENTED = {int(c) for c in ErrorCode} - {int(ErrorCode.BUSY), int(ErrorCode.CANCELED)}


@pytest.mark.timeout(600)  # 60 live requests, each within its limit (<= 1 s) + 3 s
def test_fuzzed_requests_end_cleanly(live):
    client, proc = live

    @settings(max_examples=60, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(requests())
    def one(fields):
        started = time.monotonic()
        r = client.plan(timeout=60, **fields)
        elapsed = time.monotonic() - started
        CASES["count"] += 1
        name = ErrorCode(r.error_code).name
        CASES["codes"][name] = CASES["codes"].get(name, 0) + 1
        assert r.error_code in DOCUMENTED
        assert r.success == (r.error_code == ErrorCode.NONE)
        assert r.success or r.error_msg
        assert elapsed <= fields["time_limit"] + MARGIN, (elapsed, fields.get("scene_name"), r.error_msg)
        assert proc.poll() is None

    one()
    assert client.plan(scene_name="corner", seed=1).success  # still serving
