"""Safety filters: each robot's own share of the team's barrier certificates.

Robotarium's barrier certificates (``rps.utilities.barrier_certificates``) solve one
central QP over every robot's input. Here each robot filters its own input from what
it senses (the decentralized split of Wang, Ames and Egerstedt's safety barrier
certificates): for a pair (i, j) with ``h = |x_i - x_j|^2 - D^2`` the team needs
``-2 (x_i - x_j)^T (u_i - u_j) <= gain h^3``; robot i takes
``-2 (x_i - x_j)^T u_i <= gain h^3 / 2`` and robot j the mirror half, so the two halves
add up to the pair's constraint: whenever both robots filter, the pair is safe.

Each robot's QP, ``min |u - u_nom|^2`` under its half-planes (and a box
``|u_x|, |u_y| <= limit``), has two unknowns, so it is solved exactly in closed form
(:func:`project_onto_halfplanes`): the optimum is the nominal input, its projection on
one constraint's line, or the corner of two lines; no iterative solver is needed
(``scripts/bench_safety.py`` compares it with quadprog). A nominal input that already
satisfies every constraint is returned unchanged, bit for bit. When the constraints
leave no input (robots already closer than D, boxed in), the filter brakes: a fallback
stated by :data:`BRAKE`, never an exception.

Three robot models: single integrators (:func:`single_integrator_filter`), unicycles
through a point ahead of the axle (:func:`unicycle_filter`, as Robotarium's
``create_unicycle_barrier_certificate``), and double integrators
(:func:`double_integrator_filter`, a second-order barrier). Deadlock (robots stopped
by each other away from their goals) has its own rule: :func:`keep_right`.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from choirbot.core.unicycle import UnicycleLimits

#: What a filter returns when no input satisfies its constraints: stop (an integrator's
#: zero velocity, a unicycle's zero twist, a double integrator's brake).
BRAKE = "brake"

#: Robotarium's defaults (``create_single_integrator_barrier_certificate``).
DEFAULT_GAIN = 100.0
#: A double integrator's barrier gains (1/s): both class-K rates of its second-order barrier.
DEFAULT_DI_GAIN = 2.0
#: Robotarium's projection distance (m) ahead of a unicycle's axle.
PROJECTION_DISTANCE_M = 0.05


@dataclass(frozen=True)
class Filtered:
    """A filter's output: the input to apply, and what the filter did.

    ``status``: ``"nominal"`` (unchanged), ``"filtered"`` (changed to satisfy the
    constraints, or the limit) or ``"brake"`` (no input satisfies them: :data:`BRAKE`).
    """

    u: np.ndarray
    status: str

    @property
    def changed(self) -> bool:
        return self.status != "nominal"


def project_onto_halfplanes(u_nom: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """The point nearest ``u_nom`` (d,) with ``A u <= b`` (A (K, d), b (K,)), or None
    when there is none: the exact solution of the QP in the plane (d = 2) or in space
    (d = 3, a flyer's).

    The optimum is ``u_nom`` projected onto the intersection of the planes of the
    constraints that hold with equality there, at most d independent ones, so it is
    among: ``u_nom``, its projection onto each plane, onto each two planes'
    intersection (a corner in the plane, a line in space), and in space each three
    planes' corner; the feasible candidate nearest ``u_nom`` is the optimum.
    """
    u_nom = np.asarray(u_nom, dtype=float)
    if A.shape[0] == 0:
        return u_nom
    tol = 1e-9 * (1.0 + np.abs(b))
    if np.all(A @ u_nom <= b + tol):
        return u_nom
    norms2 = np.einsum("ij,ij->i", A, A)
    rows = norms2 > 1e-24  # a constraint 0 . u <= b is feasible or not whatever u is
    if np.any(~rows & (b < -tol)):
        return None
    A, b, norms2, tol = A[rows], b[rows], norms2[rows], tol[rows]
    excess = A @ u_nom - b
    points = [u_nom - (excess / norms2)[:, None] * A]  # onto each plane
    first, second = np.triu_indices(len(b), 1)  # onto each two planes' intersection, in closed form
    g11, g22, g12 = norms2[first], norms2[second], np.einsum("ij,ij->i", A[first], A[second])
    det = g11 * g22 - g12**2
    ok = det > 1e-12 * g11 * g22  # independent planes only
    r1, r2, det = excess[first[ok]], excess[second[ok]], det[ok]
    w1, w2 = (g22[ok] * r1 - g12[ok] * r2) / det, (g11[ok] * r2 - g12[ok] * r1) / det
    points.append(u_nom - w1[:, None] * A[first[ok]] - w2[:, None] * A[second[ok]])
    if len(u_nom) == 3 and len(b) >= 3:  # a flyer's: onto each three planes' corner
        sets = np.array(list(combinations(range(len(b)), 3)))
        planes = A[sets]  # (M, 3, 3)
        ok = np.abs(np.linalg.det(planes)) > 1e-12 * np.sqrt(np.prod(norms2[sets], axis=1))
        points.append(np.linalg.solve(planes[ok], b[sets[ok]][..., None])[..., 0])
    points = np.vstack(points)
    feasible = np.all(points @ A.T <= b + tol, axis=1)
    if not np.any(feasible):
        return None
    points = points[feasible]
    return points[np.argmin(np.sum((points - u_nom) ** 2, axis=1))]


def pair_halfplanes(
    position: np.ndarray, others: np.ndarray, safety_distance: float, gain: float, dims: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """Robot i's half of each pair's constraint: rows ``-2 (x_i - x_j)^T u <= gain h^3 / 2``,
    ``h = |x_i - x_j|^2 - D^2``, one per sensed robot j (``others`` (K, dims))."""
    others = np.asarray(others, dtype=float).reshape(-1, dims)
    diff = np.asarray(position, dtype=float)[:dims] - others
    h = np.einsum("ij,ij->i", diff, diff) - safety_distance**2
    return -2.0 * diff, 0.5 * gain * h**3


def box_halfplanes(limit: float | None, dims: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``|u_k| <= limit`` for each of the ``dims`` coordinates, as half-spaces (none for
    ``limit`` None)."""
    if limit is None:
        return np.zeros((0, dims)), np.zeros(0)
    return np.vstack([np.eye(dims), -np.eye(dims)]), np.full(2 * dims, float(limit))


def solve(u_nom: np.ndarray, A: np.ndarray, b: np.ndarray, limit: float | None, dims: int = 2) -> Filtered:
    """The input nearest ``u_nom`` under the sensed robots' rows ``A u <= b`` and the
    box ``limit``, then scaled to ``|u| <= limit``: scaling towards zero keeps a safe
    input safe while ``h >= 0`` (zero is safe, the set convex)."""
    u_nom = np.asarray(u_nom, dtype=float)[:dims]
    if not np.all(np.isfinite(u_nom)) or not np.all(np.isfinite(b)):
        return Filtered(np.zeros(dims), BRAKE)  # a broken input, or a sensed robot's: stop
    box_A, box_b = box_halfplanes(limit, dims)
    A_all, b_all = np.vstack([A, box_A]), np.concatenate([b, box_b])
    u = project_onto_halfplanes(u_nom, A_all, b_all)
    if u is None:
        return Filtered(np.zeros(dims), BRAKE)
    speed = float(np.linalg.norm(u))
    if limit is not None and speed > limit:
        u = u * (limit / speed)
    return Filtered(u_nom, "nominal") if u is u_nom else Filtered(u, "filtered")


def single_integrator_filter(
    u_nom: np.ndarray,
    position: np.ndarray,
    others: np.ndarray,
    *,
    safety_distance: float,
    gain: float = DEFAULT_GAIN,
    limit: float | None = None,
    dims: int = 2,
) -> Filtered:
    """A single integrator's safe velocity (dims,) nearest ``u_nom``, given the sensed
    robots' positions ``others`` (K, dims); ``limit``: the largest speed (m/s), or None."""
    A, b = pair_halfplanes(position, others, safety_distance, gain, dims)
    return solve(u_nom, A, b, limit, dims)


def projection_point(pose: np.ndarray, distance: float = PROJECTION_DISTANCE_M) -> np.ndarray:
    """The point ``distance`` ahead of the axle of each pose (x, y, yaw) (N, 3) -> (N, 2)."""
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    return pose[:, :2] + distance * np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])])


def unicycle_filter(
    v: float,
    w: float,
    pose: np.ndarray,
    others: np.ndarray,
    *,
    safety_distance: float,
    limits: UnicycleLimits,
    gain: float = DEFAULT_GAIN,
    projection_distance: float = PROJECTION_DISTANCE_M,
) -> Filtered:
    """A unicycle's safe command (v, w) nearest (in the projection point's velocity) the
    nominal one, given its pose (x, y, yaw) and the sensed robots' poses ``others`` (K, 3).

    The point ``l`` ahead of the axle moves at ``v e + l w e_perp`` (e the heading), an
    input it can realise exactly; the single-integrator filter keeps those points
    ``D + 2 l`` apart, so the centres stay ``D`` apart. The filtered velocity maps back
    exactly to (v, w), scaled down together into the robot's limits (still safe).
    """
    pose = np.asarray(pose, dtype=float)
    heading = np.array([np.cos(pose[2]), np.sin(pose[2])])
    normal = np.array([-heading[1], heading[0]])
    l = projection_distance  # noqa: E741 - Robotarium's name for it
    p_dot = v * heading + l * w * normal
    points = projection_point(others, l) if len(others) else np.zeros((0, 2))
    A, b = pair_halfplanes(projection_point(pose, l)[0], points, safety_distance + 2 * l, gain)
    result = solve(p_dot, A, b, None)
    if result.status != "filtered":
        command = np.array([v, w], dtype=float) if result.status == "nominal" else np.zeros(2)
        return Filtered(command, result.status)
    command = np.array([heading @ result.u, (normal @ result.u) / l])
    scale = min(1.0, limits.max_linear / max(abs(command[0]), 1e-12), limits.max_angular / max(abs(command[1]), 1e-12))
    return Filtered(command * scale, "filtered")


def double_integrator_filter(
    a_nom: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    others: np.ndarray,
    others_velocity: np.ndarray,
    *,
    safety_distance: float,
    gain: float = DEFAULT_DI_GAIN,
    limit: float | None = None,
    dims: int = 2,
) -> Filtered:
    """A double integrator's safe acceleration (dims,) nearest ``a_nom``, in the plane
    or (``dims`` 3) in space.

    ``h = |dp|^2 - D^2`` has relative degree two: the barrier is ``psi = h' + k h`` with
    ``psi' + k psi >= 0`` (k = ``gain``), i.e. per pair
    ``-2 dp^T (a_i - a_j) <= 2 |dv|^2 + 2 k h' + k^2 h``, split in halves as for single
    integrators. Braking (:data:`BRAKE`, ``-k`` times the velocity, within ``limit``) when
    no acceleration in the box satisfies every half: a robot too fast to avoid a
    collision within its limit.
    """
    others = np.asarray(others, dtype=float).reshape(-1, dims)
    dp = np.asarray(position, dtype=float)[:dims] - others
    dv = np.asarray(velocity, dtype=float)[:dims] - np.asarray(others_velocity, dtype=float).reshape(-1, dims)
    h = np.einsum("ij,ij->i", dp, dp) - safety_distance**2
    h_dot = 2.0 * np.einsum("ij,ij->i", dp, dv)
    b = 0.5 * (2.0 * np.einsum("ij,ij->i", dv, dv) + 2.0 * gain * h_dot + gain**2 * h)
    result = solve(a_nom, -2.0 * dp, b, limit, dims)
    if result.status != BRAKE:
        return result
    brake = -gain * np.asarray(velocity, dtype=float)[:dims]
    size = float(np.linalg.norm(brake))
    if limit is not None and size > limit:
        brake *= limit / size
    return Filtered(brake, BRAKE)


def keep_right(u_nom: np.ndarray, angle: float = np.pi / 2) -> np.ndarray:
    """The deadlock rule's input: the nominal one turned clockwise by ``angle`` (a
    sidestep to the right, by default). Robots stopped face to face all sidestep the
    same way, as traffic keeps right: a symmetric crossing turns into a roundabout,
    which each robot leaves once its own way is free. A flyer's (3,) turns about the
    vertical: its climb is kept."""
    c, s = np.cos(angle), np.sin(angle)
    u = np.asarray(u_nom, dtype=float)
    return np.array([c * u[0] + s * u[1], -s * u[0] + c * u[1], *u[2:3]])


def unicycle_keep_right(
    v: float, w: float, yaw: float, projection_distance: float = PROJECTION_DISTANCE_M, angle: float = np.pi / 2
) -> tuple[float, float]:
    """:func:`keep_right` for a unicycle: its projection point's nominal velocity turned
    right, mapped back to (v, w) exactly (see :func:`unicycle_filter`)."""
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    normal = np.array([-heading[1], heading[0]])
    turned = keep_right(v * heading + projection_distance * w * normal, angle)
    return float(heading @ turned), float(normal @ turned) / projection_distance


@dataclass
class DeadlockRule:
    """When a robot is deadlocked, and what it does then (see :func:`keep_right`).

    Deadlocked: for ``detect_s`` (sim seconds) its nominal input asks for more than
    ``min_speed`` and the filter lets through less than ``slow_fraction`` of it: other
    robots hold it where its law would not stop. Then, until the filter lets the
    nominal input through unchanged again, the robot is given the nominal input turned
    right instead (filtered as any input). ``episodes`` counts the deadlocks.
    """

    detect_s: float = 0.5
    slow_fraction: float = 0.5
    min_speed: float = 0.02
    blocked_s: float = 0.0
    engaged: bool = False
    episodes: int = 0

    def update(self, dt: float, nominal_speed: float, speed: float, changed: bool) -> bool:
        """Account one step of ``dt`` s whose nominal input asks for ``nominal_speed``
        and the filter (which ``changed`` it, or not) lets through ``speed``; return
        whether the rule applies at this step."""
        if not changed:
            self.blocked_s, self.engaged = 0.0, False
        elif nominal_speed > self.min_speed and speed < self.slow_fraction * nominal_speed:
            self.blocked_s += dt
        if self.blocked_s >= self.detect_s and not self.engaged:
            self.engaged = True
            self.episodes += 1
        return self.engaged


def sensed_within(positions: np.ndarray, index: int, sensing_range: float) -> np.ndarray:
    """Indices of the robots within ``sensing_range`` (centre to centre, in the plane or
    in 3-D as ``positions`` (N, 2 or 3) are) of robot ``index``, itself excluded: what
    its range sensor reports."""
    d = np.linalg.norm(positions - positions[index], axis=1)
    d[index] = np.inf
    return np.flatnonzero(d <= sensing_range)
