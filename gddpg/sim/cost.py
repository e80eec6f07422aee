"""The paper's assembly cost.

Paper, Section IV-A: l(s, a) = 1e-4 ||a||_2 + ||FK(s) - p_tgt||_2, summed
here over the part's cost points (the env's reward is -l). Trajectory
optimization expands a smoothed version of it (:func:`gddpg.gps.cost.smooth_cost`,
given :data:`ACTION_WEIGHT`).
"""

from __future__ import annotations

import numpy as np

ACTION_WEIGHT = 1e-4


def assembly_cost(point_errors: np.ndarray, action: np.ndarray) -> float:
    """l(s, a) of the paper: ``point_errors`` (P, 3) = FK_p(s) - p_tgt, ``action`` normalized."""
    a = np.asarray(action, dtype=float)
    return float(ACTION_WEIGHT * np.sqrt(a @ a) + np.sqrt((point_errors * point_errors).sum(axis=-1)).sum())
