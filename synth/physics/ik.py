"""Inverse kinematics: limit-aware Levenberg-Marquardt, batched over chains and seeds.

One algorithm, two implementations:

* :func:`solve_batch` runs many chains and seeds at once on :class:`~synth.physics.chain.ChainBatch`
  (the kinematics stage's screen over thousands of compositions), and :func:`solve_batch_pose`
  the same with the orientation rows, for targets with an orientation;
* :func:`solve` runs one :class:`~synth.physics.robot.Robot` through Pinocchio (the avoidance
  planner, the RRT, refinement and the exhaustive reference search).

The algorithm: each bounded joint (prismatic, or revolute with a range under 2 pi) moves
through ``q = c + h sin(u)`` with ``c``, ``h`` the middle and half-range of its limits, so every
iterate lies within the limits without clipping; a revolute joint with a full turn of range
is wrapped into its range. The step is Levenberg-Marquardt with Sugihara's damping
``lambda = 0.1 |e|^2 + 1e-4`` (``du = J^T (J J^T + lambda I)^-1 e``), capped in size. A seed
stops on success (position error <= tolerance [m], the orientation test of
:func:`synth.model.targets.orientation_within` passed) or when its error has not improved by 1 %
in ``patience`` iterations (a local minimum). For a target with an orientation the error has
three more rows, the goal-frame rotation error's residual with its exact Jacobian
(:mod:`synth.physics.orientation`: a free axis is not driven, a loose one only beyond half its
tolerance); both implementations use the same rows.
"""

from __future__ import annotations

import zlib

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from synth.model.targets import IKSettings, Target, orientation_error, orientation_within
from synth.physics.chain import ChainBatch
from synth.physics.orientation import error_jacobian, residual
from synth.physics.robot import KinematicModel, Robot

FULL_TURN = 2.0 * np.pi - 1e-9
_DAMPING = 0.1  # lambda = _DAMPING * |e|^2 + _BIAS
_BIAS = 1e-4  # [m^2]
_IMPROVEMENT = 1e-2  # relative decrease of the error that counts as progress
_MAX_STEP = 0.5  # largest |du| per iteration (inf-norm) [rad | m-equivalent]


def seed_rng(seed: int, name: str) -> np.random.Generator:
    """The random generator of one composition: depends only on the task seed and the name."""
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


def draw_seeds(
    lower: np.ndarray, upper: np.ndarray, count: int, rng: np.random.Generator
) -> np.ndarray:
    """``count`` seeds (count, n): the mid-range configuration, then uniform random ones."""
    mid = (lower + upper) / 2.0
    seeds = rng.uniform(lower, upper, size=(count, len(lower)))
    seeds[0] = mid
    return seeds


class _Variables:
    """The change of variables q <-> u for one set of limits (arrays broadcast over batches)."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray):
        self.lower = lower
        self.full = (upper - lower) >= FULL_TURN
        self.bounded = ~self.full
        self.mid = (upper + lower) / 2.0
        self.half = (upper - lower) / 2.0
        # Without full-turn joints (the common case) each map is its bounded branch alone:
        # the same numbers as the selection between both branches, one computed.
        self.all_bounded = bool(self.bounded.all())

    def take(self, keep: np.ndarray) -> _Variables:
        """The variables of the columns ``keep`` (bool, last axis) of batched limits (n, M):
        the same values as built from the columns' limits, indexed instead of computed."""
        sub = object.__new__(_Variables)
        sub.lower, sub.full = self.lower[:, keep], self.full[:, keep]
        sub.bounded = ~sub.full
        sub.mid, sub.half = self.mid[:, keep], self.half[:, keep]
        sub.all_bounded = self.all_bounded or bool(sub.bounded.all())
        return sub

    def to_u(self, q: np.ndarray) -> np.ndarray:
        ratio = np.clip((q - self.mid) / self.half, -1.0, 1.0)
        return np.where(self.bounded, np.arcsin(ratio), q)

    def to_q(self, u: np.ndarray) -> np.ndarray:
        if self.all_bounded:
            return self.mid + self.half * np.sin(u)
        return np.where(self.bounded, self.mid + self.half * np.sin(u), u)

    def dq_du(self, u: np.ndarray) -> np.ndarray:
        if self.all_bounded:
            return self.half * np.cos(u)
        return np.where(self.bounded, self.half * np.cos(u), 1.0)

    def wrap(self, u: np.ndarray) -> np.ndarray:
        if self.all_bounded:
            return u
        return np.where(self.full, (u - self.lower) % (2.0 * np.pi) + self.lower, u)


def _cap(du: np.ndarray, axis: int) -> np.ndarray:
    biggest = np.max(np.abs(du), axis=axis, keepdims=True)
    return du * np.minimum(1.0, _MAX_STEP / np.maximum(biggest, 1e-300))


# ------------------------------------------------------------------ batched (screen)


def solve_batch(
    batch: ChainBatch, position: np.ndarray, q0: np.ndarray, settings: IKSettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position IK for every chain of a batch from its seed, seed by seed in a compiled loop
    (:func:`synth.physics.kernels.solve_position`: the batched numpy solver's operations on
    each column, in the same order; the columns are independent).

    Args:
        batch: M chains.
        position: The target p_base_target [m], shape (3,) or (3, M).
        q0: Seeds, shape (n, M), within the limits.
        settings: Tolerance, iteration cap and patience.

    Returns:
        q (n, M) the best iterate of each seed, error (M,) its position error [m], and
        converged (M,) whether error <= tolerance.
    """
    from synth.physics import kernels

    target = np.asarray(position, dtype=float).reshape(3, -1)
    q0 = np.asarray(q0, dtype=float)
    q, error = np.empty(q0.shape), np.empty(q0.shape[1])
    kernels.solve_position(
        batch.R,
        batch.p,
        batch.prismatic,
        batch.lower,
        batch.upper,
        target,
        q0,
        float(settings.tolerance),
        int(settings.max_iterations),
        int(settings.patience),
        1.0 - _IMPROVEMENT,
        FULL_TURN,
        _DAMPING,
        _BIAS,
        _MAX_STEP,
        q,
        error,
    )
    return q, error, error <= settings.tolerance


def solve_batch_pose(
    batch: ChainBatch, target: Target, q0: np.ndarray, settings: IKSettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Position and orientation IK for every chain of a batch from its seed (the 6-D screen).

    The step solves ``[J_pos; J_rot] du = [e_pos; -r]`` by damped least squares, with r the
    orientation residual of the target's tolerance and J_rot its Jacobian
    (:mod:`synth.physics.orientation`, the rows it drops zeroed).

    Args:
        batch: M chains.
        target: The target in the base frame; without a rotation this is :func:`solve_batch`.
        q0: Seeds, shape (n, M), within the limits.
        settings: Tolerances (position [m], orientation), iteration cap and patience.

    Returns:
        q (n, M) the best iterate of each seed, its position error (M,) [m], its orientation
        error (3, M) [rad] (rotation vector of R_goal^T R_tcp; zeros without a rotation), and
        converged (M,) whether both pass.
    """
    if target.rotation is None:
        q, err, ok = solve_batch(batch, target.position, q0, settings)
        return q, err, np.zeros((3, batch.size)), ok
    M = batch.size
    R_goal = np.asarray(target.rotation, dtype=float)
    p_goal = np.asarray(target.position, dtype=float).reshape(3, 1)
    tol = settings.orientation_tolerance
    var = _Variables(batch.lower, batch.upper)
    u = var.to_u(q0)
    best_u, best = u.copy(), np.full(M, np.inf)
    best_pos, best_rot = np.full(M, np.inf), np.zeros((3, M))
    stall = np.zeros(M, dtype=np.int64)
    active = np.arange(M)
    sub, sub_var = batch, var
    for _ in range(settings.max_iterations):
        ua = u[:, active]
        R_tcp, p_tcp, origins, axes = sub.pose(sub_var.to_q(ua))
        e_pos = p_goal - p_tcp
        pos = np.sqrt((e_pos * e_pos).sum(axis=0))
        e_rot = orientation_error(R_goal, R_tcp)
        r, rows = residual(e_rot, tol)
        done = (pos <= settings.tolerance) & orientation_within(e_rot, tol)
        score = np.where(done, -1.0, pos + np.sqrt((r * r).sum(axis=0)))
        better = score < best[active]
        improved = score < best[active] * (1.0 - _IMPROVEMENT)
        best_u[:, active] = np.where(better, ua, best_u[:, active])
        best_pos[active] = np.where(better, pos, best_pos[active])
        best_rot[:, active] = np.where(better, e_rot, best_rot[:, active])
        best[active] = np.where(better, score, best[active])
        stall[active] = np.where(improved, 0, stall[active] + 1)
        keep = ~done & (stall[active] < settings.patience)
        if not keep.any():
            break
        if not keep.all():
            active = active[keep]
            sub = sub.take(keep)
            sub_var = sub_var.take(keep)
            e_pos, e_rot, r, rows = e_pos[:, keep], e_rot[:, keep], r[:, keep], rows[:, keep]
            p_tcp, origins, axes, ua = (
                p_tcp[:, keep],
                origins[..., keep],
                axes[..., keep],
                ua[:, keep],
            )
        scale = sub_var.dq_du(ua)[:, None, :]
        J_pos = sub.jacobian(p_tcp, origins, axes) * scale  # (n, 3, m)
        J_ang = sub.angular_jacobian(axes).transpose(1, 0, 2)  # (3, n, m)
        J_rot = error_jacobian(e_rot, R_goal, J_ang).transpose(1, 0, 2) * rows[None] * scale
        J = np.concatenate([J_pos, J_rot], axis=1)  # (n, 6, m)
        rhs = np.concatenate([e_pos, -r])  # (6, m)
        A = np.einsum("nim,njm->mij", J, J)
        A += (_DAMPING * (rhs * rhs).sum(axis=0) + _BIAS)[:, None, None] * np.eye(6)
        y = np.linalg.solve(A, rhs.T[..., None])[..., 0].T  # (6, m)
        du = np.einsum("nim,im->nm", J, y)
        u[:, active] = sub_var.wrap(ua + _cap(du, axis=0))
    ok = best < 0.0
    return var.to_q(best_u), best_pos, best_rot, ok


# ------------------------------------------------------------------ one robot (Pinocchio)


def _error(robot: Robot, q: np.ndarray, target: Target) -> tuple[float, np.ndarray]:
    """(position error [m], orientation error (3,) [rad], zeros without a rotation) at q by
    Pinocchio's FK; the orientation error is the rotation vector of R_goal^T R_tcp."""
    pin.forwardKinematics(robot.model, robot.data, q)
    oMf = pin.updateFramePlacement(robot.model, robot.data, robot.tcp_frame)
    e_pos = target.position - oMf.translation
    pos = float(np.sqrt(e_pos @ e_pos))
    if target.rotation is None:
        return pos, np.zeros(3)
    return pos, orientation_error(target.rotation, oMf.rotation)


def joint_variables(robot: Robot) -> _Variables:
    """The robot's change of variables q <-> u (kept in ``robot.cache``)."""
    key = "ik.variables"
    var = robot.cache.get(key)
    if var is None:
        var = robot.cache[key] = _Variables(robot.lower, robot.upper)
    assert isinstance(var, _Variables)
    return var


def _solve3(A: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Solve a symmetric positive definite 3x3 system in floats (faster than LAPACK here)."""
    (a, b, c), (_, d, f), (_, _, g) = A.tolist()
    r0, r1, r2 = e.tolist()
    c00, c01, c02 = d * g - f * f, c * f - b * g, b * f - c * d
    c11, c12, c22 = a * g - c * c, b * c - a * f, a * d - b * b
    inv = 1.0 / (a * c00 + b * c01 + c * c02)
    return np.array(
        [
            (c00 * r0 + c01 * r1 + c02 * r2) * inv,
            (c01 * r0 + c11 * r1 + c12 * r2) * inv,
            (c02 * r0 + c12 * r1 + c22 * r2) * inv,
        ]
    )


def solve_from(
    robot: Robot, target: Target, q0: npt.ArrayLike, settings: IKSettings
) -> tuple[np.ndarray, float, float, bool]:
    """IK of one robot from one seed (Pinocchio FK and Jacobian).

    Returns:
        (q, position error [m], orientation error [rad] (the angle), success) of the best
        iterate.
    """
    model, data, tcp = robot.model, robot.data, robot.tcp_frame
    var = joint_variables(robot)
    q = np.clip(np.asarray(q0, dtype=float), robot.lower, robot.upper)
    u = var.to_u(q)
    rows = 3 if target.rotation is None else 6
    tol = settings.orientation_tolerance
    best: tuple[np.ndarray, float, float] = (q, np.inf, np.inf)
    best_score, stall, ok = np.inf, 0, False
    for _ in range(settings.max_iterations):
        q = var.to_q(u)
        J = pin.computeFrameJacobian(model, data, q, tcp, pin.LOCAL_WORLD_ALIGNED)  # and FK
        oMf = data.oMf[tcp]
        e = target.position - oMf.translation
        pos = float(np.sqrt(e @ e))
        rot, done = 0.0, pos <= settings.tolerance
        if target.rotation is not None:
            e_rot = orientation_error(target.rotation, oMf.rotation)
            r, kept = residual(e_rot, tol)
            rot = float(np.sqrt(e_rot @ e_rot))
            done = done and bool(orientation_within(e_rot, tol))
            J_rot = error_jacobian(e_rot, target.rotation, J[3:]) * kept[:, None]
            J = np.vstack([J[:3], J_rot])
            e = np.concatenate([e, -r])
        score = -1.0 if done else pos + float(np.sqrt(e[3:] @ e[3:]))
        if score < best_score:
            stall = 0 if score < best_score * (1.0 - _IMPROVEMENT) else stall + 1
            best_score, best = score, (q, pos, rot)
        else:
            stall += 1
        if done:
            ok = True
            break
        if stall >= settings.patience:
            break
        J = J[:rows] * var.dq_du(u)
        A = J @ J.T
        A.flat[:: rows + 1] += _DAMPING * float(e @ e) + _BIAS  # the diagonal
        du = J.T @ (_solve3(A, e) if rows == 3 else np.linalg.solve(A, e))
        biggest = float(np.abs(du).max())  # _cap of one column, in floats: the same numbers
        u = var.wrap(u + du * min(1.0, _MAX_STEP / max(biggest, 1e-300)))
    q, pos, rot = best
    return q, pos, rot, ok


def pose_rows(
    robot: Robot, target: Target, settings: IKSettings, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The IK's error and Jacobian at q (Pinocchio): e = [p_goal - p_tcp; -r] and
    J = [J_pos; J_rot] (3 or 6 rows, dropped orientation rows zero), so that a Gauss-Newton
    step ``J du = e`` moves towards the target as :func:`solve_from` does."""
    J = pin.computeFrameJacobian(
        robot.model,
        robot.data,
        np.asarray(q, dtype=float),
        robot.tcp_frame,
        pin.LOCAL_WORLD_ALIGNED,
    )
    oMf = robot.data.oMf[robot.tcp_frame]
    e = target.position - oMf.translation
    if target.rotation is None:
        return e, J[:3]
    e_rot = orientation_error(target.rotation, oMf.rotation)
    r, kept = residual(e_rot, settings.orientation_tolerance)
    J_rot = error_jacobian(e_rot, target.rotation, J[3:]) * kept[:, None]
    return np.concatenate([e, -r]), np.vstack([J[:3], J_rot])


def distinct(solutions: list[np.ndarray], q: np.ndarray, atol: float = 1e-3) -> bool:
    """True when q differs from every solution by more than atol (inf-norm)."""
    if not solutions:
        return True
    return bool(np.all(np.abs(np.asarray(solutions) - q).max(axis=1) > atol))


def solve(
    robot: Robot,
    target: Target,
    settings: IKSettings,
    *,
    seeds: npt.ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    max_solutions: int | None = None,
) -> list[np.ndarray]:
    """Distinct IK solutions of one robot (multi-start), best first by position error.

    Args:
        robot: The robot.
        target: Target in the base frame.
        settings: IK settings; ``settings.seeds`` random seeds are drawn when ``seeds`` is None.
        seeds: Seeds to start from (k, nq), tried in order.
        rng: Generator for random seeds (a fixed default when None).
        max_solutions: Stop after this many distinct solutions (``settings.max_solutions``).

    Returns:
        Solutions within the limits that meet the tolerances, verified by FK.
    """
    if seeds is None:
        rng = rng if rng is not None else np.random.default_rng(0)
        seeds = draw_seeds(robot.lower, robot.upper, settings.seeds, rng)
    limit = settings.max_solutions if max_solutions is None else max_solutions
    found: list[tuple[float, np.ndarray]] = []
    for q0 in np.atleast_2d(np.asarray(seeds, dtype=float)):
        q, pos, _, ok = solve_from(robot, target, q0, settings)
        if ok and robot.within_limits(q) and distinct([s for _, s in found], q):
            found.append((pos, q))
            if len(found) >= limit:
                break
    return [q for _, q in sorted(found, key=lambda item: item[0])]


def verify(robot: Robot, target: Target, q: np.ndarray, settings: IKSettings) -> tuple[bool, float]:
    """Independent check of a solution by Pinocchio FK: (ok, position error [m]); ok when the
    position error is within the tolerance, the orientation passes the orientation test
    (:func:`synth.model.targets.orientation_within`) and q is within the limits."""
    pos, rot = _error(robot, np.asarray(q, dtype=float), target)
    ok = (
        pos <= settings.tolerance
        and bool(orientation_within(rot, settings.orientation_tolerance))
        and robot.within_limits(q)
    )
    return ok, pos


def verify_many(
    robot: Robot | KinematicModel, target: Target, Q: np.ndarray, settings: IKSettings
) -> np.ndarray:
    """:func:`verify` of each row of Q (k, nq) at once: ok (k,) bool, each equal to
    ``verify(robot, target, Q[i], settings)[0]`` (the same Pinocchio FK, the same tests; only
    the per-solution numpy calls are batched)."""
    Q = np.asarray(Q, dtype=float).reshape(-1, robot.nq)
    model, data, tcp = robot.model, robot.data, robot.tcp_frame
    positions = np.empty((len(Q), 3))
    rotations = np.empty((len(Q), 3, 3)) if target.rotation is not None else None
    for i, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        oMf = pin.updateFramePlacement(model, data, tcp)
        positions[i] = oMf.translation
        if rotations is not None:
            rotations[i] = oMf.rotation
    e = target.position - positions
    pos = np.array([np.sqrt(row @ row) for row in e])  # as verify: a dot product a row
    ok = pos <= settings.tolerance
    if rotations is not None:
        assert target.rotation is not None
        rot = orientation_error(target.rotation, rotations.transpose(1, 2, 0))
        ok &= orientation_within(rot, settings.orientation_tolerance)
    tol = 1e-9  # as Robot.within_limits
    ok &= (robot.lower - tol <= Q).all(axis=1) & (robot.upper + tol >= Q).all(axis=1)
    return ok


def first_distinct(Q: np.ndarray, ok: np.ndarray, limit: int, atol: float = 1e-3) -> list[int]:
    """The rows of Q (k, n) that a greedy pass keeps, in order: ``ok``, and differing from every
    row kept before by more than atol (inf-norm, as :func:`distinct`), at most ``limit``."""
    rows = np.flatnonzero(ok)
    if not len(rows):
        return []
    apart = np.abs(Q[rows, None, :] - Q[None, rows, :]).max(axis=2) > atol
    if apart.sum() == len(rows) * (len(rows) - 1):  # all apart (the diagonal is not)
        return [int(r) for r in rows[:limit]]
    apart = apart.tolist()
    kept: list[int] = []
    for a in range(len(rows)):
        if all(apart[a][b] for b in kept):
            kept.append(a)
            if len(kept) >= limit:
                break
    return [int(rows[a]) for a in kept]


def orientation_of(robot: Robot, target: Target, q: np.ndarray) -> np.ndarray:
    """The orientation error (3,) [rad] of q at an oriented target (Pinocchio FK)."""
    return _error(robot, np.asarray(q, dtype=float), target)[1]
