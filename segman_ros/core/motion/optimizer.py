"""KOMO-style trajectory optimization of a pick-and-carry segment (the paper's eq. 1) on CasADi/IPOPT.

One segment is a horizon of agent positions ``a_0 .. a_T`` (the agent is a 2-DoF disc) with the
object's position following from the grasp state at each step:

* ``stable``: before the grasp step ``K`` the object stays at its start ``o0`` (fixed in the world);
  from ``K`` on it is fixed relative to the agent, ``o_t = a_t + delta`` with one offset ``delta``
  (a decision variable). Both are imposed exactly, by substitution, so they hold in every solution.
* ``touch``: at the grasp the agent disc touches the object's box: the signed distance from the
  agent to the box equals the radius (optionally within a band), and ``a_K + delta = o0``.
* ``positionDiff``: the object ends at the target, ``a_T + delta = g``, as an equality, or as the
  soft cost ``position_weight * |a_T + delta - g|^2`` (relocating obstacles near a point).
* ``stableOn``: the object rests on the floor. In the plane this means its height and tilt never
  change and its yaw is kept; objects only translate here, so it holds by construction.
* collisions: smooth signed distances of the agent disc to walls and other objects and of the
  carried object to walls and other objects, as inequalities at the middle of each step with an
  extra clearance of half the step's length. Signed distance changes at most 1:1 with position, so
  the whole straight motion between steps is covered, not only the steps. (Checking at 1/4 and
  3/4 with a quarter-step extra allows steps twice as long but costs twice the rows; per unit of
  tight corridor both cost the same, and in open space the midpoint alone is cheaper.)
* cost: squared accelerations of the agent (the carried object's are the same), a small
  path-length term, and optionally a pull of the grasp position toward a preferred point.

Each problem structure (horizon length, obstacle slots) is built once per process and cached;
everything that changes between calls (start, target, grasp step, obstacle boxes, bounds) is a
parameter or a bound. Obstacles are assigned per time step: the nearest ``options.optimizer.agent_slots`` /
``object_slots`` to the warm start, padded with far-away dummies. The Jacobian and the Hessian are
assembled from one step's derivatives mapped over the horizon (building a horizon of 60 takes
~50 ms instead of ~2 s for CasADi's whole-graph differentiation). Every solution is verified
afterwards with the exact geometry of ``geometry.py`` and reported infeasible if it fails.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Optional, Sequence

import numpy as np

from .. import geometry
from ..caches import PlannerCaches, default_caches
from ..geometry import ClearanceField, Footprint
from ..options import PlannerOptions

try:
    import casadi as ca
except ImportError:  # pragma: no cover - depends on the install
    ca = None

# The model's constants (its tuning numbers are ``options.optimizer``): the smoothing of the
# distances is part of the constraint functions themselves, the rest is layout.
EPS = 5e-4          # smoothing length of the collision distances (they under-estimate by ~EPS)
EPS_TOUCH = 2e-4    # sharper smoothing for the touch equality (corrected by +EPS_TOUCH)
RECT_WIDTH = 7      # cx, cy, cos, sin, half x, half y, radius
DUMMY = (1.0e3, 1.0e3, 1.0, 0.0, 1.0e-3, 1.0e-3, 0.0)
HESSIAN = "exact"
STRAIGHT = "straight carry"  # status of a carry solved in closed form


def clear_margin(options: PlannerOptions) -> float:
    """The clearance a position must have to be clear for the optimizer: the collision margin plus
    twice the smoothing length (the smooth distances under-estimate by up to ``EPS``)."""
    return options.opt_margin + 2 * EPS


def _sabs(z, eps):
    return ca.sqrt(z * z + eps * eps)


def _smax0(z, eps):
    return 0.5 * (z + ca.sqrt(z * z + eps * eps))


def smooth_rect_distance(px, py, rect, eps=EPS):
    """Smooth signed distance from a point to a rounded rectangle ``rect`` (RECT_WIDTH entries).

    Away from the surface it is within about ``eps`` below the exact value (a conservative
    approximation for clearance constraints); it is smooth everywhere, inside included.
    """
    dx, dy = px - rect[0], py - rect[1]
    lx = rect[2] * dx + rect[3] * dy
    ly = -rect[3] * dx + rect[2] * dy
    qx = _sabs(lx, eps) - rect[4]
    qy = _sabs(ly, eps) - rect[5]
    ux, uy = _smax0(qx, eps), _smax0(qy, eps)
    outside = ca.sqrt(ux * ux + uy * uy + eps * eps) - eps
    m = 0.5 * (qx + qy + ca.sqrt((qx - qy) ** 2 + eps * eps))
    inside = 0.5 * (m - ca.sqrt(m * m + eps * eps))
    return outside + inside - rect[6]


def rect_row(box: geometry.BoxTuple, radius: float) -> tuple:
    cx, cy, yaw, sx, sy = box
    return (cx, cy, math.cos(yaw), math.sin(yaw), sx / 2.0, sy / 2.0, radius)


@dataclasses.dataclass
class _Structure:
    T: int
    na: int
    no: int
    solver: object
    n_step: int       # constraints per step
    n_x: int
    build_seconds: float



def _assemble(nrow: int, ncol: int, rows, cols, values):
    """A sparse MX matrix from triplets (duplicates are summed)."""
    sp, where = ca.Sparsity.triplet(nrow, ncol, list(rows), list(cols), True)
    if len(where) == 0:
        return ca.MX(nrow, ncol)
    gather = ca.DM(ca.Sparsity.triplet(sp.nnz(), len(where), list(where), list(range(len(where)))), 1.0)
    return ca.MX(sp, ca.mtimes(gather, values))


def _step_function(na: int, no: int):
    """Constraints of one time step: the clearance of the agent to each of its obstacle slots and
    of the carried object to each of its slots, at the middle of the step and minus half the step
    length (which bounds the whole straight motion), and the squared step length."""
    SX = ca.SX
    p0, p1, dl = SX.sym("p0", 2), SX.sym("p1", 2), SX.sym("d", 2)
    sa, so = SX.sym("sa", RECT_WIDTH * na), SX.sym("so", RECT_WIDTH * no)
    step = p1 - p0
    extra = 0.5 * ca.sqrt(ca.sumsqr(step) + EPS * EPS)
    p = 0.5 * (p0 + p1)
    q = p + dl
    rows = [smooth_rect_distance(p[0], p[1], sa[RECT_WIDTH * k:RECT_WIDTH * (k + 1)]) - extra for k in range(na)]
    rows += [smooth_rect_distance(q[0], q[1], so[RECT_WIDTH * k:RECT_WIDTH * (k + 1)]) - extra for k in range(no)]
    rows.append(ca.sumsqr(step))
    return [p0, p1, dl, sa, so], ca.vertcat(*rows)


def _step_functions(na: int, no: int, caches: PlannerCaches):
    """The step constraints and their Jacobian and Hessian blocks (shared by every horizon)."""
    return caches.optimizer_steps.get_or_make((na, no), lambda: _make_step_functions(na, no))


def _make_step_functions(na: int, no: int):
    (p0, p1, dl, sa, so), rows = _step_function(na, no)
    z6 = ca.vertcat(p0, p1, dl)
    n_step = rows.shape[0]
    lam = ca.SX.sym("lam", n_step)
    jac6 = ca.jacobian(rows, z6)
    hes6 = ca.triu(ca.hessian(ca.dot(lam, rows), z6)[0])
    return (
        n_step,
        ca.Function("g_step", [p0, p1, dl, sa, so], [rows]),
        ca.Function("j_step", [p0, p1, dl, sa, so], [jac6.nz[:]]),
        ca.Function("h_step", [p0, p1, dl, sa, so, lam], [hes6.nz[:]]),
        jac6.sparsity().get_triplet(), hes6.sparsity().get_triplet())


def _build(T: int, na: int, no: int, max_iter: int, tol: float, cost_scale: float,
           caches: PlannerCaches) -> _Structure:
    t0 = time.perf_counter()
    SX = ca.SX
    # Variables per step: agent position a_t and grasp offset d_t (object minus agent). The
    # offsets are chained (d_t = d_{t-1}) instead of sharing one variable, so every constraint
    # touches neighbouring steps only. Derivatives are formed once for a single step and mapped
    # over the horizon; differentiating the whole graph instead costs seconds for long horizons.
    n_step, f_g, f_j, f_h, (j_rows, j_cols), (h_rows, h_cols) = _step_functions(na, no, caches)

    # The small parts (offset chain, grasp, touch, target, cost) in SX, differentiated directly.
    nx = 4 * (T + 1)
    xs = SX.sym("z", nx)
    Z = ca.reshape(xs, 4, T + 1)
    A, D = Z[0:2, :], Z[2:4, :]
    P_o0, P_g, P_pref = SX.sym("o0", 2), SX.sym("g", 2), SX.sym("pref", 2)
    P_v = SX.sym("v", T + 1)                    # one-hot: the grasp step K
    P_w = SX.sym("w", 3)                        # position weight, pull weight, length weight
    P_touch = SX.sym("touch", 7)                # touched box in the object frame (+ agent radius)
    n_slot_p = RECT_WIDTH * (na + no) * T
    P_slots = SX.sym("slots", n_slot_p)
    ps = ca.vertcat(P_o0, P_g, P_pref, P_v, P_w, P_touch, P_slots)
    dT = D[:, -1]
    rel = -dT  # the agent relative to the object
    touch = smooth_rect_distance(rel[0], rel[1], P_touch, EPS_TOUCH) + EPS_TOUCH
    tail = ca.vertcat(ca.vec(D[:, 1:] - D[:, :-1]),   # stable: one offset while carried
                      A @ P_v + dT - P_o0,            # the grasp happens where the object is
                      touch,                          # agent disc on the box surface
                      A[:, -1] + dT - P_g)            # positionDiff (bounds: equality or free)
    acc = A[:, 2:] - 2 * A[:, 1:-1] + A[:, :-2]
    vel = A[:, 1:] - A[:, :-1]
    f = (cost_scale * ca.sumsqr(acc) + P_w[0] * ca.sumsqr(A[:, -1] + dT - P_g)
         + P_w[1] * ca.sumsqr(A[:, 0] - P_pref) + P_w[2] * ca.sumsqr(vel))
    n_tail = tail.shape[0]
    sigma = SX.sym("lam_f")
    lam_tail = SX.sym("lam_tail", n_tail)
    j_tail = ca.jacobian(tail, xs)
    h_rest = ca.triu(ca.hessian(sigma * f + ca.dot(lam_tail, tail), xs)[0])
    f_tail = ca.Function("tail", [xs, ps], [tail, j_tail.nz[:], f, ca.gradient(f, xs)])
    f_hrest = ca.Function("h_rest", [xs, ps, sigma, lam_tail], [h_rest.nz[:]])

    # The whole problem in MX: the mapped step functions stay single nodes (no inlining).
    MX = ca.MX
    x = MX.sym("z", nx)
    p = MX.sym("p", ps.shape[0])
    Zm = ca.reshape(x, 4, T + 1)
    Am, Dm = Zm[0:2, :], Zm[2:4, :]
    off = ps.shape[0] - n_slot_p
    sa_m = ca.reshape(p[off:off + RECT_WIDTH * na * T], RECT_WIDTH * na, T)
    so_m = ca.reshape(p[off + RECT_WIDTH * na * T:], RECT_WIDTH * no, T)
    step_args = [Am[:, :-1], Am[:, 1:], Dm[:, 1:], sa_m, so_m]
    tail_m, jtail_nz, f_m, grad_m = f_tail(x, p)
    ng = n_step * T + n_tail
    g = ca.vertcat(ca.vec(f_g.map(T)(*step_args)), tail_m)

    # Global column of each of the six step variables: a_{t-1}, a_t, d_t.
    def col(t: int, j: int) -> int:
        return 4 * (t - 1) + j if j < 2 else 4 * t + (j - 2)

    r_idx, c_idx = [], []
    for t in range(1, T + 1):
        for i, j in zip(j_rows, j_cols):
            r_idx.append(n_step * (t - 1) + i)
            c_idx.append(col(t, j))
    tr, tc = j_tail.sparsity().get_triplet()
    r_idx += [n_step * T + i for i in tr]
    c_idx += list(tc)
    jac = _assemble(ng, nx, r_idx, c_idx, ca.vertcat(ca.vec(f_j.map(T)(*step_args)), jtail_nz))

    sig_m = MX.sym("lam_f")
    lam_m = MX.sym("lam_g", ng)
    lam_steps = ca.reshape(lam_m[:n_step * T], n_step, T)
    r_idx, c_idx = [], []
    for t in range(1, T + 1):
        for i, j in zip(h_rows, h_cols):
            a, b = col(t, i), col(t, j)
            r_idx.append(min(a, b))
            c_idx.append(max(a, b))
    hr, hc = h_rest.sparsity().get_triplet()
    r_idx += list(hr)
    c_idx += list(hc)
    if HESSIAN == "exact":
        hv = ca.vertcat(ca.vec(f_h.map(T)(*step_args, lam_steps)), f_hrest(x, p, sig_m, lam_m[n_step * T:]))
    else:
        hv = ca.vertcat(ca.MX.zeros(len(h_rows) * T, 1), f_hrest(x, p, sig_m, lam_m[n_step * T:]))
    hess = _assemble(nx, nx, r_idx, c_idx, hv)

    funcs = {
        "grad_f": ca.Function("grad_f", [x, p], [f_m, grad_m]),
        "jac_g": ca.Function("jac_g", [x, p], [g, jac]),
        "hess_lag": ca.Function("hess_lag", [x, p, sig_m, lam_m], [hess]),
    }
    f = f_m
    opts = {
        "ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
        "ipopt.max_iter": int(max_iter), "ipopt.tol": float(tol),
        "ipopt.constr_viol_tol": float(max(tol, 1e-7)),
        "ipopt.acceptable_tol": 1e-4, "ipopt.acceptable_iter": 5,
        "ipopt.mu_strategy": "adaptive",
        # Many subgoals are infeasible; this setting detects it in far fewer (and far cheaper)
        # iterations on recorded segment problems without losing feasible ones.
        "ipopt.expect_infeasible_problem": "yes",
        **funcs,
    }
    solver = ca.nlpsol("segment", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
    return _Structure(T, na, no, solver, n_step, nx, time.perf_counter() - t0)


def structure(T: int, na: int, no: int, options: PlannerOptions,
              caches: Optional[PlannerCaches] = None) -> tuple[_Structure, bool]:
    """The cached problem structure; second value: whether it was built by this call."""
    if ca is None:  # pragma: no cover
        raise RuntimeError("CasADi (package 'casadi') is not installed")
    caches = caches if caches is not None else default_caches()
    cost_scale = options.optimizer.cost_scale
    key = (T, na, no, options.optimizer_max_iterations, options.optimizer_tolerance, cost_scale)
    s = caches.optimizer_structures.get(key)
    if s is not None:
        return s, False
    s = _build(T, na, no, options.optimizer_max_iterations, options.optimizer_tolerance, cost_scale,
               caches)
    caches.optimizer_structures.put(key, s)
    return s, True


# ----------------------------------------------------------------------------- requests


@dataclasses.dataclass
class OptResult:
    """Outcome of one optimizer call. ``success`` False means infeasible (or not verified)."""

    success: bool
    status: str
    iterations: int = 0
    seconds: float = 0.0
    build_seconds: float = 0.0
    agent: Optional[np.ndarray] = None    # (T+1, 2)
    obj: Optional[np.ndarray] = None      # (T+1, 2)
    grasp_index: int = 0                  # K: first step at which the object is carried
    delta: Optional[np.ndarray] = None    # object position minus agent position while carried
    min_clearance: float = math.nan       # exact, along the densified solution


class SegmentOptimizer:
    """Pick-and-carry segments of one object in one scene configuration.

    ``agent_obstacles`` and ``object_obstacles`` are world boxes the agent, resp. the carried
    object, must avoid (walls, other objects, bounds); ``object_boxes`` are the carried object's
    boxes at ``object_pose`` (the agent must avoid them before the grasp).
    """

    def __init__(self, agent_radius: float, object_boxes: Sequence[geometry.BoxTuple],
                 object_origin: tuple[float, float], agent_obstacles: Sequence[geometry.BoxTuple],
                 object_obstacles: Sequence[geometry.BoxTuple], options: PlannerOptions,
                 bounds=None, caches: Optional[PlannerCaches] = None):
        self.r = float(agent_radius)
        self.options = options
        self.caches = caches if caches is not None else default_caches()
        ox, oy = object_origin
        self.footprint = Footprint.of_boxes(list(object_boxes), ox, oy)
        self.obstacles = list(agent_obstacles)
        agent_fp = Footprint.disc(self.r)
        self.agent_field = ClearanceField.build(agent_fp, self.obstacles, bounds)
        self.object_field = ClearanceField.build(self.footprint, list(object_obstacles), bounds)
        # Rows of the C-rectangles, for slot parameters.
        self.agent_rows = np.array([rect_row(b, self.r) for b in self.obstacles] or
                                   np.zeros((0, RECT_WIDTH)), dtype=float).reshape(-1, RECT_WIDTH)
        self.object_rows = np.array([rect_row(tuple(rc), rad) for rc, rad in
                                     zip(self.object_field.rects, self.object_field.radii)] or
                                    np.zeros((0, RECT_WIDTH)), dtype=float).reshape(-1, RECT_WIDTH)
        if bounds is not None:
            # The bounds as four thick boxes outside them, for both bodies.
            rows_a, rows_o = _bound_rows(bounds, agent_fp, self.r), _bound_rows(bounds, self.footprint, 0.0)
            self.agent_rows = np.vstack([self.agent_rows, rows_a])
            self.object_rows = np.vstack([self.object_rows, rows_o])

    # -------------------------------------------------------------- the object's own boxes
    def _own_rows(self, o0) -> np.ndarray:
        return np.array([rect_row(b, self.r) for b in self.footprint.world_boxes(*o0)])

    def touch_rows(self) -> list[tuple]:
        """Touch parameters of each of the object's boxes (object frame)."""
        return [(b[0], b[1], math.cos(b[2]), math.sin(b[2]), b[3] / 2, b[4] / 2, self.r)
                for b in self.footprint.boxes]

    def contact_distance(self, delta) -> float:
        """Exact signed distance of the agent at ``-delta`` (object frame) to the object, minus r."""
        rel = -np.asarray(delta, dtype=float)
        return min(geometry.disc_box_signed_distance(rel[0], rel[1], self.r, b) for b in self.footprint.boxes)

    # -------------------------------------------------------------- solve
    def solve(self, agent_start, object_start, object_path, *, grasp_index: int = 0,
              delta_guess=None, fix_delta: bool = False, free_start: bool = False,
              reach_path=None, soft_weight: float = 0.0, pull_point=None, pull_weight: float = 0.0,
              horizon: Optional[int] = None) -> OptResult:
        """Optimize one segment.

        object_path: warm-start waypoints of the object from ``object_start`` to the target (its
            last point). reach_path: warm-start agent waypoints from ``agent_start`` to the contact
            ``object_start - delta_guess`` (only with ``grasp_index`` > 0; sized automatically when
            ``grasp_index`` is -1). free_start: the agent's first position is free (it starts at the
            grasp; a path to it is planned separately) instead of fixed at ``agent_start``.
            fix_delta: keep the grasp offset at ``delta_guess`` (the agent carries on).
            soft_weight > 0: positionDiff as a soft cost instead of an equality.
        """
        t_start = time.perf_counter()
        opts = self.options
        o0 = np.asarray(object_start, dtype=float)
        a_start = np.asarray(agent_start, dtype=float)
        obj_path = np.asarray(object_path, dtype=float).reshape(-1, 2)
        target = obj_path[-1]
        delta0 = np.asarray(delta_guess if delta_guess is not None else o0 - a_start, dtype=float)
        margin = opts.opt_margin

        # Warm start: time steps spaced by the local clearance (short where it is tight).
        carry_pts, carry_w = self._timing(obj_path, delta0, grasped=True)
        if grasp_index != 0 and reach_path is not None:
            reach = np.asarray(reach_path, dtype=float).reshape(-1, 2)
            reach_pts, reach_w = self._timing(reach, None, grasped=False, o0=o0)
        else:
            reach_pts, reach_w = None, 0.0
        need = int(math.ceil(carry_w + reach_w))
        T = horizon or next((h for h in opts.optimizer.horizons if h >= need and h <= opts.optimizer_max_steps),
                            opts.optimizer_max_steps)
        if reach_pts is not None:
            K = int(round(T * reach_w / max(carry_w + reach_w, 1e-9)))
            K = min(max(K, 1), T - 1)
            agent_ws = np.vstack([_retime(reach_pts, K + 1)[:-1], _retime(carry_pts, T - K + 1) - delta0])
        else:
            K = 0
            agent_ws = _retime(carry_pts, T + 1) - delta0
        if free_start or reach_pts is None:
            pass
        if not free_start and reach_pts is None:
            agent_ws[0] = a_start
        na, no = opts.optimizer.agent_slots, opts.optimizer.object_slots
        st, built = structure(T, na, no, opts, self.caches)
        res = OptResult(False, "", build_seconds=st.build_seconds if built else 0.0, grasp_index=K)

        # Long steps: more than the velocity bound allows even when spread evenly.
        steps = np.hypot(*np.diff(agent_ws, axis=0).T)
        if float(steps.sum()) > T * opts.optimizer_step_length:
            res.status = "too long for the horizon"
            res.seconds = time.perf_counter() - t_start
            return res

        # Obstacle slots per step from the warm start.
        own = self._own_rows(o0)
        sa = np.zeros((T, na, RECT_WIDTH))
        so = np.zeros((T, no, RECT_WIDTH))
        a_rows_carry = self.agent_rows
        a_rows_reach = np.vstack([self.agent_rows, own]) if len(own) else self.agent_rows
        mids = 0.5 * (agent_ws[:-1] + agent_ws[1:])
        for t in range(T):
            rows = a_rows_reach if t < K else a_rows_carry
            pts = np.vstack([agent_ws[t], mids[t], agent_ws[t + 1]])
            sa[t] = _nearest(rows, pts, na)
            if t >= K:
                so[t] = _nearest(self.object_rows, pts + delta0, no)
            else:
                so[t] = DUMMY
        # Bounds on the constraints: per step the agent slots, the object slots, the step length.
        # Padding slots and the object's rows before the grasp get no lower bound.
        n = st.n_step
        lbg_step = np.zeros((T, n))
        ubg_step = np.full((T, n), np.inf)
        lbg_step[:, :na] = np.where(sa[:, :, 0] >= DUMMY[0], -np.inf, margin)
        lbg_step[:, na:na + no] = np.where(
            (so[:, :, 0] >= DUMMY[0]) | (np.arange(T) < K)[:, None], -np.inf, margin)
        ubg_step[:, -1] = opts.optimizer_step_length ** 2
        if K > 0:
            # The approach step ends touching the object it reaches for: that slot needs no
            # margin beyond the checker's tolerance.
            for k in range(na):
                if _is_own(sa[K - 1, k], own):
                    lbg_step[K - 1, k] = -0.5 * opts.check_tolerance
        # Tail: stable chain (2T), grasp continuity (2), touch (1), positionDiff (2).
        tail_lb = np.zeros(2 * T + 5)
        tail_ub = np.zeros(2 * T + 5)
        # touch within a band: the smooth distance differs from the exact one by ~1e-7, which a
        # fixed grasp offset could not make up.
        band = opts.optimizer.touch_band * opts.check_tolerance
        tail_lb[-3], tail_ub[-3] = -band, band
        if soft_weight > 0.0:
            tail_lb[-2:], tail_ub[-2:] = -np.inf, np.inf
        lbg = np.concatenate([lbg_step.ravel(), tail_lb])
        ubg = np.concatenate([ubg_step.ravel(), tail_ub])

        # Variables (a_t, d_t) per step and their bounds.
        x0 = np.column_stack([agent_ws, np.tile(delta0, (T + 1, 1))]).ravel()
        lbx = np.full(st.n_x, -np.inf)
        ubx = np.full(st.n_x, np.inf)
        if not free_start:
            lbx[0:2] = ubx[0:2] = a_start
        if fix_delta:
            lbx[2:4] = ubx[2:4] = delta0  # the chain carries it along
        v = np.zeros(T + 1)
        v[K] = 1.0
        touch = self._touch_params(delta0)
        pref = np.asarray(pull_point if pull_point is not None else a_start, dtype=float)
        weights = [soft_weight, pull_weight, 1e-2]
        p = np.concatenate([o0, target, pref, v, weights, touch,
                            sa.reshape(T, -1).T.ravel(order="F"), so.reshape(T, -1).T.ravel(order="F")])
        sol = st.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = st.solver.stats()
        res.iterations = int(stats.get("iter_count", 0))
        res.status = str(stats.get("return_status", ""))
        z = np.asarray(sol["x"]).ravel().reshape(T + 1, 4)
        agent = z[:, 0:2].copy()
        delta = z[-1, 2:4].copy()
        obj = np.where((np.arange(T + 1) >= K)[:, None], agent + delta, o0)
        res.agent, res.obj, res.delta = agent, obj, delta
        converged = res.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        ok, why, clr = self._verify(agent, obj, K, delta, o0, target, soft_weight > 0.0,
                                    None if free_start else a_start)
        res.min_clearance = clr
        res.success = bool(converged and ok)
        if converged and not ok:
            res.status = f"verification failed: {why}"
        res.seconds = time.perf_counter() - t_start
        return res

    def straight_carry(self, object_start, target, delta) -> Optional[OptResult]:
        """eq. 1 in closed form for a rigid carry along a straight line: with the grasp offset
        fixed and the straight motion clear by the margin, no constraint binds and the straight
        line (zero acceleration between its ends) is the optimum. None when it is not clear;
        the caller then asks IPOPT. Exact where IPOPT keeps half a step of extra clearance: in a
        tight turn those millimetres decide how many re-grasps it takes."""
        t0 = time.perf_counter()
        o0 = np.asarray(object_start, dtype=float)
        g = np.asarray(target, dtype=float)
        d = np.asarray(delta, dtype=float)
        if abs(self.contact_distance(d)) > 0.5 * self.options.check_tolerance:
            return None  # not touching: no grasp
        tuning = self.options.optimizer
        n = max(1, int(math.ceil(float(np.hypot(*(g - o0))) / tuning.straight_spacing)))
        obj = o0 + np.linspace(0.0, 1.0, n + 1)[:, None] * (g - o0)
        # Clearance is 1-Lipschitz: points a check step apart bound it between them to half of that.
        fine = geometry.densify(obj, tuning.straight_check_step)
        clr = min(float(self.agent_field.clearance_batch(fine - d).min()),
                  float(self.object_field.clearance_batch(fine).min())) - 0.5 * tuning.straight_check_step
        if clr < self.options.opt_margin:
            return None
        return OptResult(True, STRAIGHT, seconds=time.perf_counter() - t0, agent=obj - d, obj=obj,
                         grasp_index=0, delta=d.copy(), min_clearance=clr)

    def _touch_params(self, delta) -> np.ndarray:
        """Touch the object box nearest to the agent at ``-delta``."""
        rel = -np.asarray(delta, dtype=float)
        rows = self.touch_rows()
        dists = [geometry.point_box_signed_distance(rel[0], rel[1], b) for b in self.footprint.boxes]
        return np.array(rows[int(np.argmin(dists))], dtype=float)

    def _timing(self, path, delta, grasped: bool, o0=None) -> tuple[np.ndarray, float]:
        """Dense path points and the number of steps it needs: a step may be up to twice the
        clearance left beyond the margin (then the half-step extra still fits; 80 % of that for
        room), capped by the step length. Returns the densified path and the fractional step count."""
        opts = self.options
        tuning = opts.optimizer
        pts = geometry.densify(path, tuning.timing_spacing)
        if grasped:
            clr = np.minimum(self.agent_field.clearance_batch(pts - delta),
                             self.object_field.clearance_batch(pts))
        else:
            clr = self.agent_field.clearance_batch(pts)
        allowed = np.clip(tuning.step_clearance_factor * (clr - opts.opt_margin - 2 * EPS),
                          tuning.min_step_length, opts.optimizer_step_length)
        seg = np.hypot(*np.diff(pts, axis=0).T)
        need = seg / np.minimum(allowed[:-1], allowed[1:])
        weights = np.concatenate([[0.0], np.cumsum(need)])
        return np.column_stack([pts, weights]), float(weights[-1])

    def _verify(self, agent, obj, K, delta, o0, target, soft, a_start):
        """Exact checks of a solution: clearance along the densified motion, touch, target."""
        tol = self.options.check_tolerance
        step = self.options.optimizer.verify_step
        ca_ = self.agent_field.clearance_batch(geometry.densify(agent, step))
        clr = float(ca_.min())
        # Before the grasp the agent must also stay off the object it is about to take.
        if K > 0:
            own = ClearanceField.build(Footprint.disc(self.r), self.footprint.world_boxes(*o0))
            clr = min(clr, float(own.clearance_batch(geometry.densify(agent[:K + 1], step)).min()))
        carried = geometry.densify(obj[K:], step)
        clr = min(clr, float(self.object_field.clearance_batch(carried).min()))
        if clr < -0.5 * tol:
            return False, f"penetration {-clr * 1000:.2f} mm", clr
        gap = self.contact_distance(delta)
        if abs(gap) > 0.5 * tol:
            return False, f"no contact ({gap * 1000:.2f} mm)", clr
        if np.hypot(*(agent[K] + delta - o0)) > 1e-4:
            return False, "object jumps at the grasp", clr
        if not soft and np.hypot(*(obj[-1] - target)) > 1e-4:
            return False, "target missed", clr
        if a_start is not None and np.hypot(*(agent[0] - a_start)) > 1e-6:
            return False, "start moved", clr
        return True, "", clr


def _bound_rows(bounds, footprint: Footprint, radius: float) -> np.ndarray:
    """Four thick rectangles just outside the bounds, as C-rectangles of ``footprint``."""
    t = 1.0
    bx0, bx1, by0, by1 = bounds.x_min, bounds.x_max, bounds.y_min, bounds.y_max
    w, h = bx1 - bx0 + 2 * t, by1 - by0 + 2 * t
    boxes = [((bx0 + bx1) / 2, by0 - t / 2, 0.0, w, t), ((bx0 + bx1) / 2, by1 + t / 2, 0.0, w, t),
             (bx0 - t / 2, (by0 + by1) / 2, 0.0, t, h), (bx1 + t / 2, (by0 + by1) / 2, 0.0, t, h)]
    rects, radii = geometry.c_space_rects(footprint, boxes)
    return np.array([rect_row(tuple(rc), rad) for rc, rad in zip(rects, radii)])


def _rows_distance(rows: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Exact signed distances (minus radius) of points to rect rows, shape (len(pts), len(rows))."""
    dx = pts[:, 0:1] - rows[:, 0]
    dy = pts[:, 1:2] - rows[:, 1]
    qx = np.abs(rows[:, 2] * dx + rows[:, 3] * dy) - rows[:, 4]
    qy = np.abs(-rows[:, 3] * dx + rows[:, 2] * dy) - rows[:, 5]
    out = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(np.maximum(qx, qy), 0)
    return out - rows[:, 6]


def _nearest(rows: np.ndarray, pts: np.ndarray, k: int) -> np.ndarray:
    out = np.tile(np.array(DUMMY, dtype=float), (k, 1))
    if len(rows) == 0:
        return out
    d = _rows_distance(rows, pts).min(axis=0)
    order = np.argsort(d, kind="stable")[:k]
    out[:len(order)] = rows[order]
    return out


def _is_own(row: np.ndarray, own: np.ndarray) -> bool:
    return bool(len(own)) and bool(np.any(np.all(np.abs(own - row) < 1e-12, axis=1)))


def _retime(pts_w: np.ndarray, n: int) -> np.ndarray:
    """``n`` points along a path, evenly spaced in its step weights (column 2)."""
    w = pts_w[:, 2]
    if w[-1] <= 0.0:
        return np.repeat(pts_w[:1, :2], n, axis=0) if len(pts_w) == 1 or np.allclose(pts_w[0, :2], pts_w[-1, :2]) \
            else np.linspace(pts_w[0, :2], pts_w[-1, :2], n)
    u = np.linspace(0.0, w[-1], n)
    return np.column_stack([np.interp(u, w, pts_w[:, 0]), np.interp(u, w, pts_w[:, 1])])


# ----------------------------------------------------------------------------- contact configuration

def _contact_solver(n_slots: int, options: PlannerOptions, caches: PlannerCaches):
    key = (n_slots, options.optimizer_max_iterations, options.optimizer_tolerance)
    return caches.contact_solvers.get_or_make(key, lambda: _make_contact_solver(n_slots, options))


def _make_contact_solver(n_slots: int, options: PlannerOptions):
    d = ca.SX.sym("delta", 2)
    P_o0, P_pref = ca.SX.sym("o0", 2), ca.SX.sym("pref", 2)
    P_touch = ca.SX.sym("touch", 7)
    P_s = ca.SX.sym("S", RECT_WIDTH * n_slots)
    a = P_o0 - d
    rows = [smooth_rect_distance(a[0], a[1], P_s[RECT_WIDTH * k:RECT_WIDTH * (k + 1)]) for k in range(n_slots)]
    rel = -d
    touch = smooth_rect_distance(rel[0], rel[1], P_touch, EPS_TOUCH) + EPS_TOUCH
    g = ca.vertcat(touch, *rows)
    f = ca.sumsqr(d - P_pref)
    s = ca.nlpsol("contact", "ipopt", {"x": d, "p": ca.vertcat(P_o0, P_pref, P_touch, P_s), "f": f, "g": g},
                  {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
                   "ipopt.max_iter": int(options.optimizer_max_iterations),
                   "ipopt.tol": float(options.optimizer_tolerance)})
    return s


def contact_configuration(opt: SegmentOptimizer, object_pos, delta_pref, delta_start) -> OptResult:
    """A grasp offset ``delta`` (object minus agent) with the agent touching the object at
    ``object_pos`` and clear of everything else, near ``delta_pref``; from ``delta_start``."""
    t0 = time.perf_counter()
    n_slots = opt.options.optimizer.contact_slots
    solver = _contact_solver(n_slots, opt.options, opt.caches)
    o0 = np.asarray(object_pos, dtype=float)
    d0 = np.asarray(delta_start, dtype=float)
    slots = _nearest(opt.agent_rows, (o0 - d0)[None, :], n_slots)
    p = np.concatenate([o0, np.asarray(delta_pref, dtype=float), opt._touch_params(d0), slots.ravel()])
    band = opt.options.optimizer.touch_band * opt.options.check_tolerance
    lbg = np.concatenate([[-band], np.full(n_slots, opt.options.opt_margin)])
    ubg = np.concatenate([[band], np.full(n_slots, np.inf)])
    sol = solver(x0=d0, p=p, lbg=lbg, ubg=ubg)
    st = solver.stats()
    d = np.asarray(sol["x"]).ravel()
    res = OptResult(False, str(st.get("return_status", "")), int(st.get("iter_count", 0)))
    res.delta = d
    a = o0 - d
    res.agent = a[None, :]
    clr = opt.agent_field.clearance(float(a[0]), float(a[1]))
    res.min_clearance = clr
    ok = res.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    gap = opt.contact_distance(d)
    res.success = bool(ok and clr >= min(0.0, opt.options.opt_margin) and abs(gap) <= 0.5 * opt.options.check_tolerance)
    if ok and not res.success:
        res.status = "verification failed"
    res.seconds = time.perf_counter() - t0
    return res
