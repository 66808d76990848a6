"""The KOMO-style segment optimizer: every constraint holds in its solutions, infeasible
subgoals are reported as such, problem structures are built once."""
import numpy as np

from segman_ros.core import geometry
from segman_ros.core.motion import optimizer
from segman_ros.core.options import PlannerOptions
from segman_ros.core.scene import Bounds

OPTS = PlannerOptions()
R = 0.15                      # agent radius
OBJ = (0.0, 0.0, 0.0, 0.2, 0.2)  # object box at its origin (0, 0)
BOUNDS = Bounds(-2, 2, -2, 2)
# A corridor along x, 0.5 m wide (y in [-0.25, 0.25]), from x = -1 to 1, open at both ends.
CORRIDOR = [(0.0, 0.3, 0.0, 2.0, 0.1), (0.0, -0.3, 0.0, 2.0, 0.1)]


def _opt(obstacles=CORRIDOR):
    return optimizer.SegmentOptimizer(R, [OBJ], (0.0, 0.0), obstacles, obstacles, OPTS, BOUNDS)


def _path(a, b, n=30):
    return np.linspace(a, b, n)


def _check_solution(opt, res, o0, target, soft=False):
    """The constraints of eq. 1, checked on the solution with the exact geometry."""
    K = res.grasp_index
    agent, obj = res.agent, res.obj
    # stable: fixed in the world before the grasp, fixed relative to the agent from it on.
    assert np.allclose(obj[:K], o0, atol=1e-12)
    assert np.allclose(obj[K:] - agent[K:], res.delta, atol=1e-9)
    # touch: the agent disc on the object's box at the grasp, and the object does not jump.
    assert abs(opt.contact_distance(res.delta)) <= 0.5 * OPTS.check_tolerance
    assert np.hypot(*(agent[K] + res.delta - o0)) <= 1e-6
    # positionDiff (equality unless soft).
    if not soft:
        assert np.hypot(*(obj[-1] - target)) <= 1e-4
    # stableOn holds by construction: positions are planar and the object's yaw never changes.
    # Step length bound.
    assert np.hypot(*np.diff(agent, axis=0).T).max() <= OPTS.optimizer_step_length + 1e-6
    # Collisions, along the whole straight motion between steps.
    walls = opt.obstacles
    dense_agent = geometry.densify(agent, 0.002)
    assert geometry.discs_clearance(dense_agent, R, walls).min() >= -0.5 * OPTS.check_tolerance
    carried = geometry.densify(obj[K:], 0.002)
    for p in carried if walls else []:
        placed = (p[0], p[1], 0.0, OBJ[3], OBJ[4])
        assert min(geometry.box_box_signed_distance(placed, w) for w in walls) >= -0.5 * OPTS.check_tolerance
    if K > 0:  # before the grasp the agent stays off the object
        own = [(o0[0], o0[1], 0.0, OBJ[3], OBJ[4])]
        approach = geometry.densify(agent[:K + 1], 0.002)
        assert geometry.discs_clearance(approach, R, own).min() >= -0.5 * OPTS.check_tolerance


def test_carry_through_a_corridor_keeps_every_constraint():
    opt = _opt()
    o0, target = np.array([-1.3, 0.0]), np.array([1.3, 0.1])
    delta = np.array([0.1 + R, 0.0])   # agent behind (left of) the object, touching its face
    a0 = o0 - delta
    res = opt.solve(a0, o0, _path(o0, target), delta_guess=delta, fix_delta=True)
    assert res.success, res.status
    assert np.allclose(res.agent[0], a0) and np.allclose(res.delta, delta)
    _check_solution(opt, res, o0, target)


def test_reach_then_carry_keeps_the_object_still_until_the_grasp():
    opt = _opt(obstacles=[])
    o0, target = np.array([0.0, 0.0]), np.array([0.8, 0.5])
    a0 = np.array([-0.8, -0.6])
    delta = np.array([0.1 + R, 0.0])
    reach = np.array([a0, o0 - delta])
    res = opt.solve(a0, o0, _path(o0, target), grasp_index=-1, delta_guess=delta, reach_path=reach)
    assert res.success, res.status
    assert res.grasp_index > 0
    assert np.allclose(res.agent[0], a0)
    _check_solution(opt, res, o0, target)


def test_regrasp_with_a_free_contact_touches():
    opt = _opt()
    o0, target = np.array([-0.5, 0.0]), np.array([0.5, -0.1])
    guess = np.array([0.1 + R - 0.01, 0.03])  # not quite on the surface
    res = opt.solve(o0 - guess, o0, _path(o0, target), delta_guess=guess, free_start=True,
                    pull_point=o0 - guess, pull_weight=1.0)
    assert res.success, res.status
    _check_solution(opt, res, o0, target)


def test_infeasible_subgoals_are_reported_infeasible():
    opt = _opt()
    o0 = np.array([-0.5, 0.0])
    delta = np.array([0.1 + R, 0.0])
    # The end fixes the agent at target - delta, inside the corridor's wall.
    res = opt.solve(o0 - delta, o0, _path(o0, [0.0, 0.23]), delta_guess=delta, fix_delta=True)
    assert not res.success
    # Through a closed wall: a full barrier between start and target.
    barrier = CORRIDOR + [(0.0, 0.0, 0.0, 0.1, 0.6)]
    opt2 = _opt(barrier)
    res2 = opt2.solve(o0 - delta, o0, _path(o0, [0.6, 0.0]), delta_guess=delta, fix_delta=True)
    assert not res2.success
    assert res2.status  # a reason is given


def test_soft_position_diff_ends_near_an_unreachable_point():
    opt = _opt()
    o0 = np.array([-0.5, 0.0])
    delta = np.array([0.1 + R, 0.0])
    target = np.array([0.2, 0.2])  # the object would overlap the upper wall there
    res = opt.solve(o0 - delta, o0, _path(o0, target), delta_guess=delta, fix_delta=True,
                    soft_weight=OPTS.position_weight)
    assert res.success, res.status
    end = res.obj[-1]
    assert np.hypot(*(end - target)) < 0.15
    assert end[1] <= 0.25 - 0.1 + 1e-3  # stayed inside the corridor
    _check_solution(opt, res, o0, target, soft=True)


def test_structures_are_built_once_and_reused():
    opt = _opt(obstacles=[])
    o0 = np.array([0.0, 0.0])
    delta = np.array([0.1 + R, 0.0])
    first = opt.solve(o0 - delta, o0, _path(o0, [0.3, 0.0], 5), delta_guess=delta, fix_delta=True)
    again = opt.solve(o0 - delta, o0, _path(o0, [0.0, 0.3], 5), delta_guess=delta, fix_delta=True)
    assert first.success and again.success
    assert len(first.agent) == len(again.agent)
    assert again.build_seconds == 0.0
    key = (len(again.agent) - 1, OPTS.optimizer.agent_slots, OPTS.optimizer.object_slots,
           OPTS.optimizer_max_iterations, OPTS.optimizer_tolerance, OPTS.optimizer.cost_scale)
    assert key in opt.caches.optimizer_structures


def test_too_long_segments_are_rejected_without_solving():
    opt = _opt(obstacles=[])
    o0 = np.array([-1.6, 0.0])
    delta = np.array([0.1 + R, 0.0])
    far = OPTS.replace(optimizer_max_steps=12)
    short = optimizer.SegmentOptimizer(R, [OBJ], (0.0, 0.0), [], [], far, BOUNDS)
    res = short.solve(o0 - delta, o0, _path(o0, [1.6, 0.0]), delta_guess=delta, fix_delta=True)
    assert not res.success and res.iterations == 0 and "too long" in res.status
    assert opt is not None


def test_contact_configuration_touches_and_is_clear():
    opt = _opt()
    o0 = np.array([0.0, 0.0])
    start = np.array([0.2, 0.1])   # agent overlapping the object and grazing the lower wall
    res = optimizer.contact_configuration(opt, o0, np.array([0.3, 0.0]), start)
    assert res.success, res.status
    assert abs(opt.contact_distance(res.delta)) <= 0.5 * OPTS.check_tolerance
    assert res.min_clearance >= 0.0


def test_smooth_distance_is_close_and_conservative_outside():
    import casadi as ca
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    rect = ca.SX.sym("r", optimizer.RECT_WIDTH)
    f = ca.Function("f", [x, y, rect], [optimizer.smooth_rect_distance(x, y, rect)])
    box = (0.1, -0.2, 0.5, 0.6, 0.3)
    row = optimizer.rect_row(box, 0.0)
    rng = np.random.default_rng(0)
    for px, py in rng.uniform(-1, 1, size=(300, 2)):
        exact = geometry.point_box_signed_distance(px, py, box)
        smooth = float(f(px, py, row))
        assert abs(smooth - exact) <= 1.5 * optimizer.EPS
        if exact > 0.01:
            assert smooth <= exact


def test_straight_carry_is_exact_and_keeps_every_constraint():
    opt = _opt()
    o0, target = np.array([-0.8, 0.0]), np.array([0.6, 0.05])
    delta = np.array([0.1 + R, 0.0])
    res = opt.straight_carry(o0, target, delta)
    assert res is not None and res.success and res.status == optimizer.STRAIGHT
    assert res.iterations == 0 and np.allclose(res.obj[-1], target, atol=1e-12)
    # Every point on the straight line, evenly spaced.
    u = (target - o0) / np.hypot(*(target - o0))
    rel = res.obj - o0
    assert np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0]).max() < 1e-12
    assert np.ptp(np.hypot(*np.diff(res.obj, axis=0).T)) < 1e-9
    assert res.min_clearance >= OPTS.collision_margin
    _check_solution(opt, res, o0, target)


def test_straight_carry_declines_what_comes_within_the_margin():
    opt = _opt()
    delta = np.array([0.1 + R, 0.0])
    o0 = np.array([-0.8, 0.0])
    # The corridor's inner faces are at y = +-0.25 and the agent (radius 0.15) rides level with
    # the object: ending at y = 0.1 it touches the wall, at 0.098 it is exactly the margin off
    # (which the bound between checks cannot confirm), at 0.095 5 mm off.
    assert opt.straight_carry(o0, np.array([0.5, 0.1]), delta) is None
    assert opt.straight_carry(o0, np.array([0.5, 0.098]), delta) is None
    assert opt.straight_carry(o0, np.array([0.5, 0.095]), delta) is not None
    # A grasp offset that does not touch the object is no grasp.
    assert opt.straight_carry(o0, np.array([0.5, 0.0]), delta * 1.1) is None
