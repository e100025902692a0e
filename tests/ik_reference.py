"""The batched numpy position IK that :func:`synth.physics.ik.solve_batch`'s compiled loop
replaced, kept as the reference it is tested against bit for bit (``tests/test_ik.py``)."""

from __future__ import annotations

import numpy as np

from synth.model.targets import IKSettings
from synth.physics.chain import ChainBatch
from synth.physics.ik import _BIAS, _DAMPING, _IMPROVEMENT, _cap, _Variables

_COFACTOR_TERMS = (  # rows of A (3, 3) flattened: cofactor = A[i] A[j] - A[k] A[l]
    np.array([4, 2, 1, 0, 1, 0]),
    np.array([8, 5, 5, 8, 2, 4]),
    np.array([5, 1, 2, 2, 0, 1]),
    np.array([5, 8, 4, 2, 5, 1]),
)
_SYMMETRIC = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])  # (c00 c01 c02 c11 c12 c22) -> 3 x 3


def _solve_sym3(A: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Solve (3, 3, M) symmetric positive definite systems A y = r (r: (3, M)) by the
    adjugate of A's upper triangle (a, b, c; d, e; f): cofactors c00 = d f - e e,
    c01 = c e - b f, c02 = b e - c d, c11 = a f - c c, c12 = b c - a e, c22 = a d - b b, all
    six in one product each, det = a c00 + b c01 + c c02 and y_i = (c_i0 r0 + c_i1 r1 +
    c_i2 r2) / det, each sum in that order (the same numbers as written out term by term)."""
    F = A.reshape(9, -1)
    i, j, k, m = _COFACTOR_TERMS
    cofactors = F[i] * F[j] - F[k] * F[m]
    first = F[:3] * cofactors[:3]
    inv_det = 1.0 / (first[0] + first[1] + first[2])
    terms = cofactors[_SYMMETRIC].reshape(3, 3, -1) * r[None]
    return (terms[:, 0] + terms[:, 1] + terms[:, 2]) * inv_det


def solve_batch_numpy(
    batch: ChainBatch,
    position: np.ndarray,
    q0: np.ndarray,
    settings: IKSettings,
    compact_below: float = 0.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position IK for every chain of a batch from its seed.

    Args:
        batch: M chains.
        position: The target p_base_target [m], shape (3,) or (3, M).
        q0: Seeds, shape (n, M), within the limits.
        settings: Tolerance, iteration cap and patience.

    Returns:
        q (n, M) the best iterate of each seed, error (M,) its position error [m], and
        converged (M,) whether error <= tolerance.
    """
    M = batch.size
    target = np.asarray(position, dtype=float).reshape(3, -1)
    var = _Variables(batch.lower, batch.upper)
    best_u = var.to_u(q0)
    best = np.full(M, np.inf)
    # The state of the seeds still running, compacted (column k is seed active[k]); a seed
    # that stops hands its best iterate back to best_u and best. Its column is computed on,
    # unread (``live`` False), until at most compact_below of the columns still run: then
    # the state is compacted (a copy of every array; each column's numbers are its own).
    active = np.arange(M)
    sub, sub_var, sub_target = batch, var, target
    u, bu, bn = best_u.copy(), best_u.copy(), best.copy()
    stall = np.zeros(M, dtype=np.int64)
    live = np.ones(M, dtype=bool)
    for _ in range(settings.max_iterations):
        p_tcp, origins, axes = sub.forward(sub_var.to_q(u))
        err = sub_target - p_tcp
        norm = np.sqrt((err * err).sum(axis=0))
        better = norm < bn
        improved = norm < bn * (1.0 - _IMPROVEMENT)
        bu = np.where(better, u, bu)
        bn = np.where(better, norm, bn)
        stall = np.where(improved, 0, stall + 1)
        keep = live & (norm > settings.tolerance) & (stall < settings.patience)
        stop = live & ~keep
        if stop.any():
            best_u[:, active[stop]], best[active[stop]] = bu[:, stop], bn[stop]
        live = keep
        running = int(np.count_nonzero(keep))
        if not running:
            break
        if running <= compact_below * len(keep):
            active = active[keep]
            sub = sub.take(keep)
            sub_var = sub_var.take(keep)
            sub_target = sub_target[:, keep] if sub_target.shape[1] > 1 else sub_target
            err, origins, axes, p_tcp, u = (
                err[:, keep],
                origins[..., keep],
                axes[..., keep],
                p_tcp[:, keep],
                u[:, keep],
            )
            norm, bu, bn, stall = norm[keep], bu[:, keep], bn[keep], stall[keep]
            live = np.ones(running, dtype=bool)
        J = sub.jacobian(p_tcp, origins, axes) * sub_var.dq_du(u)[:, None, :]  # (n, 3, m)
        A = (J[:, :, None, :] * J[:, None, :, :]).sum(axis=0)  # (3, 3, m)
        lam = _DAMPING * norm * norm + _BIAS
        A[0, 0] += lam
        A[1, 1] += lam
        A[2, 2] += lam
        y = _solve_sym3(A, err)
        du = (J * y[None]).sum(axis=1)  # (n, m)
        u = sub_var.wrap(u + _cap(du, axis=0))
    best_u[:, active[live]], best[active[live]] = bu[:, live], bn[live]
    q = var.to_q(best_u)
    return q, best, best <= settings.tolerance
