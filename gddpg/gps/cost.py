"""Quadratic trajectory costs, and the second-order expansion of the assembly cost around sample trajectories.

The LQG backward pass needs cost_t(x, u) = 1/2 z^T C_t z + c_t^T z + const_t,
z = [x; u]. The paper's cost (Sec. IV-A) is l(s, a) = w ||a|| + sum_p ||FK_p(s) - p_tgt||
(w = 1e-4, :data:`gddpg.sim.cost.ACTION_WEIGHT`); the env's state carries the
point errors FK_p(s) - p_tgt in one block (:data:`gddpg.sim.layout.STATE_POINT_ERRORS`), so
(as in GPS, which puts end-effector points in the state) the point cost is a
function of the state alone and its expansion is analytic: the derivatives of
:func:`smooth_cost` placed in that block, no MuJoCo Jacobian. The Euclidean
norm has no second derivative at zero, which the expansion needs, so
:func:`smooth_cost` replaces each ||d|| by sqrt(||d||^2 + alpha) (the l1-l2
penalty of the GPS reference code, without its quadratic part). The block and
the weight are the caller's (:class:`AssemblyCost`' ``point_slice`` and
``action_weight``): this package knows no env.

Time alignment. The env's reward r_t = -(1e-4 ||u_t|| + point_cost(x_{t+1}));
here cost_t = point_cost(x_t) + 1e-4 ||u_t|| for t < T plus a final
point_cost(x_T), so sum_t cost_t = -(return) + point_cost(x_0), a constant
the controller cannot change. :mod:`gddpg.gps.supervision` re-aligns the two
when it turns Q-functions into the critic's reward scale.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from gddpg.gps.gaussian import symmetrize
from gddpg.validation import check_array, check_positive

SMOOTHING = 1e-8  # m^2: smooth_cost's default alpha; the norm is smoothed below about 0.1 mm


def smooth_cost(
    point_errors: np.ndarray, action: np.ndarray, action_weight: float, alpha: float = SMOOTHING
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The paper's cost with each norm smoothed, sum_p sqrt(||d_p||^2 + alpha) + action_weight sqrt(||u||^2 + alpha),
    and its derivatives.

    Args:
        point_errors: (P, 3) point minus target, m.
        action: (dU,) normalized action.
        action_weight: the action norm's weight (the assembly env's :data:`gddpg.sim.cost.ACTION_WEIGHT`, 1e-4).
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
    l_u = action_weight * u / ru
    l_uu = action_weight * (np.eye(u.size) / ru - np.outer(u, u) / ru**3)
    return float(r.sum() + action_weight * ru), grad_d.ravel(), hess_d, l_u, l_uu


@dataclass
class QuadraticCost:
    """cost_t(x, u) = 1/2 z^T C_t z + c_t^T z + const_t for t < T, and 1/2 x^T C_final x + c_final^T x + const_final
    at T.

    Attributes:
        C: (T, dX+dU, dX+dU) Hessians (symmetrized on construction).
        c: (T, dX+dU) linear terms.
        const: (T,) constant terms.
        C_final, c_final, const_final: the final state cost (``C_final`` and ``c_final`` are required,
            ``const_final`` defaults to 0; dX is inferred from ``C_final``).
        action_const: (T,) the part of ``const`` that belongs to the action
            terms; the state cost of step t is 1/2 x^T C_xx x + c_x^T x +
            const_t - action_const_t (used only to re-align Q-values with the
            env's rewards in :mod:`gddpg.gps.supervision`).
    """

    C: np.ndarray
    c: np.ndarray
    const: np.ndarray
    C_final: np.ndarray
    c_final: np.ndarray
    const_final: float = 0.0
    action_const: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        self.C = symmetrize(check_array("C", self.C, 3))
        T, dZ, _ = self.C.shape
        self.c = check_array("c", self.c, 2, (T, dZ))
        self.const = check_array("const", self.const, 1, (T,))
        self.C_final = symmetrize(check_array("C_final", self.C_final, 2))
        dX = self.C_final.shape[0]
        if not 0 < dX < dZ or self.C_final.shape != (dX, dX):
            raise ValueError(f"C_final must have shape (dX, dX) with 0 < dX < dX+dU = {dZ}; got {self.C_final.shape}")
        self.c_final = check_array("c_final", self.c_final, 1, (dX,))
        self.const_final = float(self.const_final)
        self.action_const = (
            np.zeros(T) if self.action_const is None else check_array("action_const", self.action_const, 1, (T,))
        )

    @property
    def T(self) -> int:
        return self.C.shape[0]

    @property
    def dX(self) -> int:
        return self.C_final.shape[0]

    @property
    def dU(self) -> int:
        return self.C.shape[1] - self.dX

    @classmethod
    def time_invariant(cls, Q: np.ndarray, R: np.ndarray, T: int, Q_final: np.ndarray | None = None) -> QuadraticCost:
        """1/2 x^T Q x + 1/2 u^T R u at every step and 1/2 x^T Q_final x at T (Q_final defaults to zero)."""
        Q, R = np.asarray(Q, float), np.asarray(R, float)
        dX, dU = Q.shape[0], R.shape[0]
        C = np.zeros((dX + dU, dX + dU))
        C[:dX, :dX], C[dX:, dX:] = Q, R
        return cls(
            np.repeat(C[None], T, axis=0),
            np.zeros((T, dX + dU)),
            np.zeros(T),
            np.zeros((dX, dX)) if Q_final is None else Q_final,
            np.zeros(dX),
        )

    def evaluate(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Per-step costs of trajectories X (N, T+1, dX), U (N, T, dU): shape (N, T+1), the last column the final
        cost."""
        Z = np.concatenate([X[:, :-1], U], axis=2)
        step = 0.5 * np.einsum("nti,tij,ntj->nt", Z, self.C, Z) + np.einsum("nti,ti->nt", Z, self.c) + self.const
        xT = X[:, -1]
        final = 0.5 * np.einsum("ni,ij,nj->n", xT, self.C_final, xT) + xT @ self.c_final + self.const_final
        return np.concatenate([step, final[:, None]], axis=1)


SUPERVISOR_L2 = 1000.0  # 1/m: the trajectory optimizer's default quadratic point weight (see AssemblyCost)


@dataclass(frozen=True)
class AssemblyCost:
    """The paper's assembly cost on the env's state, smoothed as :func:`smooth_cost` (with its own ``alpha``).

    cost_t = sum_p [sqrt(||x[points]_p||^2 + alpha) + 1/2 l2 ||x[points]_p||^2] + action_weight sqrt(||u_t||^2 + alpha).

    For the assembly env: ``AssemblyCost(STATE_POINT_ERRORS, ACTION_WEIGHT)``
    (:data:`gddpg.sim.layout.STATE_POINT_ERRORS`, :data:`gddpg.sim.cost.ACTION_WEIGHT`).

    The l2 term is the quadratic half of the GPS reference's l1-l2 point
    penalty (cbfinn/gps ``cost_fk``/``evall1l2term``: 1/2 l2 d^2 + l1 sqrt(alpha + d^2),
    l1 = 0.1, l2 = 10 in ``experiments/mjc_example/hyperparams.py``); the
    env's reward (the paper's Sec. IV-A cost) does not have it, so it only
    shapes what the trajectory optimizer minimizes. Why it matters: the
    Hessian of sqrt(d^2 + alpha) along the direction to the target is
    alpha / (d^2 + alpha)^(3/2), 0.03 /m at d = 3 mm (alpha = 1e-6), so far
    from the hole the quadratic expansion is almost linear in the approach
    direction. LQR on a linear cost wants an unbounded step: only the KL bound
    stops it, the predicted improvement overshoots what the samples then
    show, and the trust region shrinks toward its floor. A quadratic term gives the model a
    minimum at the target and curvature l2 in every direction; the
    controller covariance Q_uu^-1 then also narrows as the cost-to-go grows
    steeper. With l2 = 1000 /m the l1 term (gradient 1) dominates below
    1/l2 = 1 mm, the scale of the start disc, so the sub-millimetre end is
    still the paper's norm (``python -m gddpg bench supervisor`` measures it; the
    documentation's supervisor page has the figures).

    Args:
        point_slice: where the stacked point errors (P x 3, m) sit in the state
            (the assembly env's :data:`~gddpg.sim.layout.STATE_POINT_ERRORS`, 12:21).
        action_weight: the weight of the action norm (the assembly env's :data:`gddpg.sim.cost.ACTION_WEIGHT`,
            1e-4), >= 0.
        alpha: the smoothing of each norm, m^2. Default 1e-6 (1 mm), coarser
            than :data:`SMOOTHING` (1e-8): the expansion is averaged
            over samples, and when one sample is seated (curvature
            1/sqrt(alpha) = 1e4 at 0.1 mm smoothing) and the others are
            millimetres away, the averaged quadratic overstates their cost.
            The GPS reference smooths with 1e-5.
        l2: weight of the quadratic term, 1/m (0: the paper's cost as printed, smoothed).
    """

    point_slice: slice
    action_weight: float
    alpha: float = 1e-6
    l2: float = 0.0

    def __post_init__(self) -> None:
        check_positive("action_weight", self.action_weight, 0.0, inclusive_lo=True)
        check_positive("alpha", self.alpha, 0.0)
        check_positive("l2", self.l2, 0.0, inclusive_lo=True)
        n = self.point_slice.stop - self.point_slice.start
        if n <= 0 or n % 3 or (self.point_slice.step not in (None, 1)):
            raise ValueError(f"point_slice must be a contiguous slice of 3P coordinates; got {self.point_slice!r}")

    def state_cost(self, X: np.ndarray) -> np.ndarray:
        """sum_p sqrt(||e_p||^2 + alpha) + 1/2 l2 ||e_p||^2 for states X (..., dX)."""
        e = np.asarray(X)[..., self.point_slice]
        e = e.reshape(*e.shape[:-1], -1, 3)
        d2 = (e * e).sum(axis=-1)
        return (np.sqrt(d2 + self.alpha) + 0.5 * self.l2 * d2).sum(axis=-1)

    def action_cost(self, U: np.ndarray) -> np.ndarray:
        """action_weight sqrt(||u||^2 + alpha) for actions U (..., dU)."""
        U = np.asarray(U)
        return self.action_weight * np.sqrt((U * U).sum(axis=-1) + self.alpha)

    def evaluate(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Per-step costs (N, T+1) of X (N, T+1, dX), U (N, T, dU); the last column is the final state cost."""
        s = self.state_cost(X)
        s[:, :-1] += self.action_cost(U)
        return s

    def expand(self, X: np.ndarray, U: np.ndarray) -> QuadraticCost:
        """Second-order expansion around each sample trajectory, averaged over samples (as the reference does).

        Each sample's expansion l + g^T dz + 1/2 dz^T H dz around its z_n is
        written in absolute coordinates (C = H, c = g - H z_n, const = l - g^T z_n
        + 1/2 z_n^T H z_n) and the N results are averaged. Derivatives are
        analytic (:func:`smooth_cost` on the state's point errors).

        Args:
            X: (N, T+1, dX) states; a single trajectory (T+1, dX) is accepted.
            U: (N, T, dU) actions, or (T, dU).
        """
        X, U = np.asarray(X, float), np.asarray(U, float)
        if X.ndim == 2:
            X, U = X[None], U[None]
        X = check_array("X", X, 3)
        N, T1, dX = X.shape
        U = check_array("U", U, 3, (N, T1 - 1, None))
        T, dU = T1 - 1, U.shape[2]
        sl = self.point_slice
        if sl.stop > dX:
            raise ValueError(f"point_slice {sl} does not fit in the state of dimension {dX}")
        P = (sl.stop - sl.start) // 3
        dZ = dX + dU
        C, c, const, action_const = np.zeros((T, dZ, dZ)), np.zeros((T, dZ)), np.zeros(T), np.zeros(T)
        CT, cT, constT = np.zeros((dX, dX)), np.zeros(dX), 0.0
        zeros_u = np.zeros(dU)
        for n in range(N):
            for t in range(T1):
                x = X[n, t]
                u = U[n, t] if t < T else zeros_u
                _, l_d, l_dd, l_u, l_uu = smooth_cost(x[sl].reshape(P, 3), u, self.action_weight, self.alpha)
                if self.l2:
                    l_d = l_d + self.l2 * x[sl]
                    l_dd = l_dd + self.l2 * np.eye(3 * P)
                ls = float(self.state_cost(x))
                # state part, absolute coordinates
                e = x[sl]
                Hs, gs = l_dd, l_d - l_dd @ e
                cs = ls - l_d @ e + 0.5 * e @ l_dd @ e
                if t == T:
                    CT[sl, sl] += Hs / N
                    cT[sl] += gs / N
                    constT += cs / N
                    continue
                la = float(self.action_cost(u))
                ca = la - l_u @ u + 0.5 * u @ l_uu @ u
                C[t, sl, sl] += Hs / N
                C[t, dX:, dX:] += l_uu / N
                c[t, sl] += gs / N
                c[t, dX:] += (l_u - l_uu @ u) / N
                const[t] += (cs + ca) / N
                action_const[t] += ca / N
        return QuadraticCost(C, c, const, CT, cT, constT, action_const)


def stationary_tail(cost: QuadraticCost, gamma: float) -> QuadraticCost:
    """The cost with its final-state term charged as if the last state persisted forever (x 1/(1 - gamma)).

    The critic learns a stationary, infinite-horizon discounted Q (the
    observation has no clock, and the replay buffer bootstraps through the
    time limit), while the supervisor's backward pass ends at T: its Q^to
    falls toward zero near the horizon wherever the part is, and regressing
    the critic onto that drags the
    critic's values in the supervisor's region below its own estimates and
    drives the actor away. Charging the final cost 1/(1 - gamma) times makes
    Q^to the discounted value of staying where the rollout ended, the same
    quantity the critic's time-limit bootstrap assumes.
    """
    k = 1.0 / (1.0 - gamma) if gamma < 1.0 else float(cost.T)
    return dataclasses.replace(
        cost, C_final=cost.C_final * k, c_final=cost.c_final * k, const_final=cost.const_final * k
    )
