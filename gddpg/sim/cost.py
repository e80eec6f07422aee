"""The paper's assembly cost and its smoothed, twice-differentiable version.

Paper, Section IV-A: l(s, a) = 1e-4 ||a||_2 + ||FK(s) - p_tgt||_2, summed
here over the part's cost points (the env's reward is -l). The Euclidean
norm has no second derivative at zero, which trajectory optimization needs,
so :func:`smooth_cost` replaces each ||d|| by sqrt(||d||^2 + alpha) (the
l1-l2 penalty of the GPS reference code, without its quadratic part), with
``alpha`` small against the task's sub-millimetre scale.
"""

from __future__ import annotations

import numpy as np

ACTION_WEIGHT = 1e-4
SMOOTHING = 1e-8  # m^2: the norm is smoothed below about 0.1 mm


def assembly_cost(point_errors: np.ndarray, action: np.ndarray) -> float:
    """l(s, a) of the paper: ``point_errors`` (P, 3) = FK_p(s) - p_tgt, ``action`` normalized."""
    a = np.asarray(action, dtype=float)
    return float(ACTION_WEIGHT * np.sqrt(a @ a) + np.sqrt((point_errors * point_errors).sum(axis=-1)).sum())


def smooth_cost(point_errors: np.ndarray, action: np.ndarray, alpha: float = SMOOTHING) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Smoothed cost and its derivatives.

    Args:
        point_errors: (P, 3) point minus target, m.
        action: (dU,) normalized action.
        alpha: smoothing of each norm, m^2 (the action norm uses alpha too).

    Returns:
        (l, l_d, l_dd, l_u, l_uu): the cost, its gradient (3P,) and Hessian
        (3P, 3P) with respect to the stacked point errors, and its gradient
        (dU,) and Hessian (dU, dU) with respect to the action.
    """
    d = np.asarray(point_errors, dtype=float)
    r = np.sqrt((d * d).sum(axis=1) + alpha)  # (P,)
    grad_d = d / r[:, None]
    hess_blocks = np.eye(3)[None] / r[:, None, None] - d[:, :, None] * d[:, None, :] / r[:, None, None] ** 3
    P = d.shape[0]
    hess_d = np.zeros((3 * P, 3 * P))
    for i in range(P):
        hess_d[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = hess_blocks[i]
    u = np.asarray(action, dtype=float)
    ru = np.sqrt(u @ u + alpha)
    l_u = ACTION_WEIGHT * u / ru
    l_uu = ACTION_WEIGHT * (np.eye(u.size) / ru - np.outer(u, u) / ru**3)
    return float(r.sum() + ACTION_WEIGHT * ru), grad_d.ravel(), hess_d, l_u, l_uu
