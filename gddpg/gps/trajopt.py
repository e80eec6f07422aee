"""The iLQG trajectory-optimization loop on a Gymnasium env (the semi-supervisor of paper Sec. III, Alg. 1 lines 5-10).

One iteration: sample N rollouts from the current controller
(``sample_data``), fit linear-Gaussian dynamics (``fit_dynamics``, with a
GMM prior that persists across iterations), expand the cost around the
samples, adapt the trust region from the previous update's predicted and
actual improvement, and solve eq. (13) by the dual of eq. (14)
(``constrained_update``) with the previous controller as p_hat. Used alone
this is the "GPS-style model-based" baseline; guided-DDPG
(:mod:`gddpg.guided.algorithm`) calls the same pieces with the linearized
actor as p_hat at the first sub-iteration (Alg. 1 lines 4 and 8).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from gddpg.gps.cost import AssemblyCost, QuadraticCost, stationary_tail
from gddpg.gps.dynamics import DynamicsPrior, LinearGaussianDynamics, fit_dynamics
from gddpg.gps.lqr import (
    ActionLimits,
    ConstrainedUpdate,
    QuuNotPositiveDefinite,
    TrustRegion,
    constrained_update,
    expected_cost,
    improvement,
)
from gddpg.gps.policy import LinearGaussianPolicy
from gddpg.gps.supervision import implausible_supervision, supervision_q_values
from gddpg.validation import check_fractions, check_int, check_positive

log = logging.getLogger(__name__)


class Controller(Protocol):
    """Anything :func:`sample_data` can run: ``act(t, state, observation, rng) -> action``."""

    def act(self, t: int, x: np.ndarray, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...


@dataclass
class Samples:
    """N fixed-length rollouts.

    Attributes:
        X: (N, T+1, dX) Markov states (``env.get_state()``), x_0 after reset.
        U: (N, T, dU) actions as applied (clipped to the action space).
        obs: (N, T+1, dO) observations (what an actor sees at each x_t).
        R: (N, T) rewards (r_t = -cost of (u_t, x_{t+1})).
        success: (N,) the env's ``info["success"]`` at the last step.
        finals: each rollout's last ``info`` (its episode statistics, e.g. the
            peak force), or empty where samples were built by hand.
    """

    X: np.ndarray
    U: np.ndarray
    obs: np.ndarray
    R: np.ndarray
    success: np.ndarray
    finals: list[dict] = field(default_factory=list)

    @property
    def returns(self) -> np.ndarray:
        """Undiscounted return of each rollout, (N,)."""
        return self.R.sum(axis=1)


def _default_state(env: Any) -> np.ndarray:
    return env.unwrapped.get_state()


def action_box(env: Any, action_bound: np.ndarray | float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The box a controller's actions are clipped to: the env's action box, or its middle ``action_bound`` (b in
    (0, 1], one or one per action dimension; see :func:`sample_data`)."""
    low, high = env.action_space.low.astype(float), env.action_space.high.astype(float)
    if action_bound is not None:
        b = check_fractions("action_bound", action_bound, low.shape)
        mid, half = (low + high) / 2, (high - low) / 2
        low, high = np.maximum(low, mid - b * half), np.minimum(high, mid + b * half)
    return low, high


def sample_data(
    env: Any,
    controller: Controller,
    n: int,
    rng: np.random.Generator,
    reset_seed: int | None = None,
    state_fn: Callable[[Any], np.ndarray] = _default_state,
    action_bound: np.ndarray | float | None = None,
) -> Samples:
    """Roll ``controller`` out ``n`` times for the env's full horizon (paper Alg. 1 line 6, ``sample_data``).

    Args:
        env: a Gymnasium env with fixed-length episodes (the assembly env:
            ``terminate_on_success=False``, truncation at ``horizon``).
        controller: a :class:`Controller`, e.g. a :class:`~gddpg.gps.policy.LinearGaussianPolicy`
            (acts on the state) or an :class:`~gddpg.gps.policy.ActorController` (acts on the observation).
        n: number of rollouts, >= 1.
        rng: the controller's noise; when ``reset_seed`` is None it also
            draws each rollout's reset seed (random initial states).
        reset_seed: reset every rollout with this seed (one fixed initial
            condition, as GPS's "conditions").
        state_fn: reads the Markov state from the env (default ``env.unwrapped.get_state()``;
            the assembly env's are :data:`gddpg.sim.supervisor.STATE_FUNCTIONS`).
        action_bound: b in (0, 1], per action dimension or one for all: the
            controller's actions are clipped to the middle b of the env's
            action box (and recorded clipped, so the dynamics fit sees what
            ran). None (default): the whole box. A linear-Gaussian controller
            has no bound of its own; guided-DDPG passes its actor's range here
            (``supervisor_action_bound``).
    """
    n = check_int("n", n, 1)
    X, U, OBS, R, S, finals = [], [], [], [], [], []
    low, high = action_box(env, action_bound)
    for _ in range(n):
        seed = int(rng.integers(2**31 - 1)) if reset_seed is None else int(reset_seed)
        obs, _ = env.reset(seed=seed)
        xs, us, os_, rs = [state_fn(env)], [], [obs], []
        done, t, info = False, 0, {}
        while not done:
            u = np.clip(np.asarray(controller.act(t, xs[-1], obs, rng), float), low, high)
            obs, r, terminated, truncated, info = env.step(u)
            xs.append(state_fn(env))
            us.append(u)
            os_.append(obs)
            rs.append(r)
            done = terminated or truncated
            t += 1
        if terminated:
            raise ValueError(
                "the env terminated before its horizon: trajectory optimization needs fixed-length episodes "
                "(make the env with terminate_on_success=False)"
            )
        (
            X.append(xs),
            U.append(us),
            OBS.append(os_),
            R.append(rs),
            S.append(bool(info.get("success", False))),
            finals.append(info),
        )
    lengths = {len(u) for u in U}
    if len(lengths) != 1:
        raise ValueError(
            f"rollouts have different lengths {sorted(lengths)}: trajectory optimization needs fixed-length episodes"
        )
    return Samples(np.array(X), np.array(U), np.array(OBS), np.array(R, dtype=float), np.array(S), finals)


@dataclass
class IterationLog:
    """One iteration of :class:`TrajectoryOptimizer`.

    Attributes:
        iteration: 0-based index.
        sample_cost: mean over the rollouts of sum_t cost_t = -(return) (the env's cost, unsmoothed).
        success_rate: fraction of rollouts seated at the end.
        laplace_cost: Laplace estimate of the expected cost of the sampled controller under the fitted dynamics.
        predicted_improvement, actual_improvement: of the previous update (None at iteration 0).
        step_mult: trust-region multiplier after adaptation.
        kl_target, kl, eta, converged: of this iteration's constrained update.
        error: why the update failed (the controller was then kept), else None.
    """

    iteration: int
    sample_cost: float
    success_rate: float
    laplace_cost: float
    predicted_improvement: float | None
    actual_improvement: float | None
    step_mult: float
    kl_target: float
    kl: float
    eta: float
    converged: bool
    error: str | None = None

    def __str__(self) -> str:
        pred = (
            ""
            if self.predicted_improvement is None
            else f" predicted {self.predicted_improvement:+.4f} actual {self.actual_improvement:+.4f}"
        )
        return (
            f"iter {self.iteration:2d}: cost {self.sample_cost:.4f} success {self.success_rate:.2f} "
            f"laplace {self.laplace_cost:.4f}{pred}"
            f" step_mult {self.step_mult:.3f} KL {self.kl:.3f}/{self.kl_target:.3f} eta {self.eta:.3e}"
            f"{'' if self.converged else ' (not converged)'}"
            + ("" if self.error is None else f" FAILED, controller kept: {self.error}")
        )


@dataclass
class TrajectoryOptimizer:
    """iLQG with fitted dynamics and a KL trust region on a fixed-horizon env.

    Args:
        env: the env (e.g. ``gddpg.make_env("lego-2x2", horizon=50)``): a Gymnasium env with
            ``env.unwrapped.horizon`` steps per episode.
        cost_model: expands the cost around samples, e.g. the assembly env's
            ``AssemblyCost(STATE_POINT_ERRORS, ACTION_WEIGHT)`` (:class:`~gddpg.gps.cost.AssemblyCost`).
        policy: the initial controller; default N(0, init_var I) at every step.
        init_var: variance of the default initial controller (normalized action units^2).
        init_std: if given, overrides ``init_var``: the default initial
            controller's std in normalized action units, one number or one per action
            dimension, > 0. The assembly env's std as a fraction of its actuator limits is
            :func:`gddpg.sim.supervisor.action_std` (0.01: 1.5 N m on the UR5's big joints at any ``torque_scale``).
        n_samples: rollouts per iteration (N), >= 2.
        reject_factor: when the samples of an update's controller cost more
            than this many times the samples it was computed from, the update
            is rejected and redone with a tenth of the trust region (see
            :meth:`_reject`); None never rejects (GPS's behaviour). Default 5:
            at full torque on lego-2x2 (``bench supervisor``, 5 seeds x 30
            iterations) the mean cost of consecutive iterations that did not
            diverge changed by up to 2.4x (samples seated or on the rim),
            while a divergence multiplied it by 9 to 130; a factor of 2
            rejected ordinary noise and pinned the trust region at its floor.
        trust_region: the adaptive epsilon (default :class:`~gddpg.gps.lqr.TrustRegion`).
        use_prior: fit the dynamics with the GMM prior (:class:`~gddpg.gps.dynamics.DynamicsPrior`).
        prior: a prior to use (and keep updating); default a fresh one when ``use_prior``.
        reset_seed: one fixed initial condition (see :func:`sample_data`), or None for random starts.
        seed: seeds the controller noise and the reset seeds.
        eta: the starting dual variable (carried over between iterations).
        state_fn: reads the state from the env (see :func:`sample_data`);
            default ``env.unwrapped.get_state()``, the assembly env's full 27-dim state (the paper
            keeps the wrench in it); :func:`gddpg.sim.supervisor.state_without_wrench` works better on contact.
        control_limited: each update keeps the mean action at the samples' mean states inside the box the actions
            run in (:class:`~gddpg.gps.lqr.ActionLimits`, control-limited DDP), with no feedback on the dimensions
            it leaves on a bound; False (default) is the reference's unconstrained LQG, whose commands past the box
            are clipped where they run, a saturation the linear model does not see.
        action_bound: the middle of the env's action box that the controller's rollouts run in (what
            :func:`sample_data` is given, :func:`action_box`); None: the whole box. Read by the control-limited update.
    """

    env: Any
    cost_model: AssemblyCost
    policy: LinearGaussianPolicy | None = None
    init_var: float = 1e-4
    init_std: np.ndarray | float | None = None
    n_samples: int = 5
    reject_factor: float | None = 5.0
    trust_region: TrustRegion = field(default_factory=TrustRegion)
    use_prior: bool = True
    prior: DynamicsPrior | None = None
    reset_seed: int | None = None
    seed: int = 0
    eta: float = 1.0
    state_fn: Callable[[Any], np.ndarray] = _default_state
    control_limited: bool = False
    action_bound: np.ndarray | float | None = None
    history: list[IterationLog] = field(default_factory=list, init=False)  # one entry per iteration
    samples: Samples | None = field(default=None, init=False)  # the last iteration's samples

    def __post_init__(self) -> None:
        self.n_samples = check_int("n_samples", self.n_samples, 2)
        check_positive("init_var", self.init_var, 0.0)
        self.rng = np.random.default_rng(self.seed)
        self.T = int(self.env.unwrapped.horizon)
        self.dU = int(np.prod(self.env.action_space.shape))
        if self.policy is None:
            self.env.reset(seed=self.seed)
            dX = np.asarray(self.state_fn(self.env)).size
            var = self.init_var if self.init_std is None else self._init_std() ** 2
            self.policy = LinearGaussianPolicy.constant(self.T, dX, self.dU, var)
        if self.use_prior and self.prior is None:
            self.prior = DynamicsPrior()
        self._prev: tuple[LinearGaussianPolicy, LinearGaussianDynamics, QuadraticCost] | None = None
        self._prev_sample_cost = float("inf")  # mean cost of the samples _prev was fitted to
        self._prev_limits: ActionLimits | None = None  # the box _prev's update had
        if self.reject_factor is not None:
            check_positive("reject_factor", self.reject_factor, 1.0)
        self.dynamics: LinearGaussianDynamics | None = None  # fitted to the last samples
        self.cost: QuadraticCost | None = None  # expanded at the last samples
        self.sampled_policy: LinearGaussianPolicy | None = None  # the controller that produced the last samples

    def _init_std(self) -> np.ndarray:
        """:attr:`init_std` per action dimension, (dU,); ValueError unless every entry is a finite number > 0."""
        std = np.asarray(self.init_std, dtype=np.float64)
        if std.shape not in ((), (self.dU,)) or not np.all(np.isfinite(std) & (std > 0)):
            raise ValueError(
                f"init_std must be one std or {self.dU} (one per action dimension), each > 0; got {self.init_std!r}"
            )
        return np.broadcast_to(std, (self.dU,))

    def update(
        self,
        samples: Samples,
        reference: LinearGaussianPolicy | None = None,
        adapt: bool = True,
        model: tuple[LinearGaussianDynamics, QuadraticCost] | None = None,
    ) -> IterationLog:
        """Fit, adapt and update from ``samples`` (Alg. 1 lines 7-9).

        Args:
            samples: rollouts of ``reference``.
            reference: p_hat of eq. (13), the linear-Gaussian controller that
                produced ``samples``: the linearized actor
                (:func:`~gddpg.gps.policy.linearize_policy`) at guided-DDPG's
                first sub-iteration; default :attr:`policy` (the previous update's result).
            adapt: adapt the trust region from the previous update's predicted
                and actual improvement. That comparison assumes ``samples`` came
                from the controller the previous update returned; pass False
                when they did not (e.g. the first sub-iteration of a new
                guided-DDPG epoch, whose samples come from the actor).
            model: what :meth:`fit` returned for ``samples``, when it was called already (line 7 apart from line 9).
        """
        sampled = self.policy if reference is None else reference
        sample_cost = float(-samples.returns.mean())
        if reference is None and self.rejects(samples, adapt):
            return self._reject(samples, sample_cost)
        dyn, cost = self.fit(samples) if model is None else model
        predicted = actual = None
        if adapt and self._prev is not None:
            prev_policy, prev_dyn, prev_cost = self._prev
            predicted, actual = improvement(prev_policy, sampled, prev_dyn, prev_cost, dyn, cost)
            self.trust_region.adapt(predicted, actual)
        kl_target = self.trust_region.kl_target(self.T)
        error = None
        limits = self.action_limits(samples)
        try:
            res = constrained_update(dyn, cost, sampled, kl_target, eta=self.eta, limits=limits)
        except QuuNotPositiveDefinite as e:
            # diagnosable, not fatal: keep the controller, shrink the trust region to its minimum
            error = str(e)
            log.warning(
                "trajectory update failed, keeping the sampled controller and shrinking the trust region: %s", error
            )
            self.trust_region.step_mult = self.trust_region.min_mult
            res = ConstrainedUpdate(
                policy=sampled,
                eta=self.eta,
                kl=0.0,
                kl_target=kl_target,
                converged=False,
                constraint_active=True,
                iterations=0,
            )
        entry = IterationLog(
            iteration=len(self.history),
            sample_cost=float(-samples.returns.mean()),
            success_rate=float(samples.success.mean()),
            laplace_cost=expected_cost(sampled, dyn, cost),
            predicted_improvement=predicted,
            actual_improvement=actual,
            step_mult=self.trust_region.step_mult,
            kl_target=res.kl_target,
            kl=res.kl,
            eta=res.eta,
            converged=res.converged,
            error=error,
        )
        self._prev = (sampled, dyn, cost)
        self._prev_limits = limits
        self._prev_sample_cost = sample_cost
        self.dynamics, self.cost, self.samples, self.sampled_policy = dyn, cost, samples, sampled
        self.policy, self.eta = res.policy, res.eta
        self.history.append(entry)
        log.info("%s", entry)
        return entry

    def action_limits(self, samples: Samples) -> ActionLimits | None:
        """The control-limited update's box at ``samples``' mean states (None unless :attr:`control_limited`)."""
        if not self.control_limited:
            return None
        low, high = action_box(self.env, self.action_bound)
        return ActionLimits(low, high, samples.X[:, :-1].mean(axis=0))

    def rejects(self, samples: Samples, adapt: bool = True) -> bool:
        """Whether :meth:`update` rejects ``samples`` of :attr:`policy`: they cost more than ``reject_factor`` times
        the samples of the update before (see :meth:`_reject`)."""
        return (
            self.reject_factor is not None
            and adapt
            and self._prev is not None
            and float(-samples.returns.mean()) > self.reject_factor * self._prev_sample_cost
        )

    def fit(
        self, samples: Samples, cost_model: AssemblyCost | None = None
    ) -> tuple[LinearGaussianDynamics, QuadraticCost]:
        """Alg. 1 line 7: the GMM prior takes ``samples``, the dynamics is fitted to them, the cost expanded around
        them.

        Args:
            samples: rollouts of one controller.
            cost_model: the cost to expand (default :attr:`cost_model`).
        """
        if self.prior is not None:
            self.prior.update(samples.X, samples.U)
        return fit_dynamics(samples.X, samples.U, self.prior), (
            self.cost_model if cost_model is None else cost_model
        ).expand(samples.X, samples.U)

    def q_targets(
        self, samples: Samples, method: str = "quadratic", gamma: float = 0.99
    ) -> tuple[np.ndarray, str | None]:
        """Q^to of eq. (15) for every (s_t, a_t) of ``samples`` of the current controller (Alg. 1 line 11), and why
        they cannot be used (None: they can).

        ``"quadratic"``: the model is :meth:`fit` to the samples, on the
        paper's cost (an :class:`AssemblyCost`'s ``l2`` shaping term dropped:
        Q^to is in the critic's reward scale) with its final term charged as
        a stationary tail (:func:`gddpg.gps.cost.stationary_tail`), and the
        values are those of :attr:`policy` (:func:`gddpg.gps.supervision_q_values`).
        ``"monte_carlo"``: the samples' discounted returns, with the same tail.
        The reason is :func:`gddpg.gps.supervision.implausible_supervision`'s.

        Args:
            samples: rollouts of :attr:`policy`, (N, T).
            method: "quadratic" or "monte_carlo".
            gamma: the critic's discount (< 1 for the tail).
        """
        dynamics = cost = None
        if method == "quadratic":
            paper_cost = (
                dataclasses.replace(self.cost_model, l2=0.0)
                if isinstance(self.cost_model, AssemblyCost)
                else self.cost_model
            )
            dynamics, cost = self.fit(samples, paper_cost)
            cost = stationary_tail(cost, gamma)
        q = supervision_q_values(samples, method, dynamics, cost, self.policy, discount=gamma, stationary_tail=True)
        return q, implausible_supervision(q, samples.R, gamma, dynamics, self.policy)

    # the state a checkpoint keeps: everything the optimizer changes as it runs (its settings are the constructor's)
    STATE = (
        "policy",
        "trust_region",
        "prior",
        "eta",
        "history",
        "samples",
        "dynamics",
        "cost",
        "sampled_policy",
        "_prev",
        "_prev_sample_cost",
        "_prev_limits",
    )

    def state_dict(self) -> dict[str, Any]:
        """What :meth:`load_state_dict` needs to continue exactly: the controller, trust region, prior, dual, history,
        last fit and the noise generator."""
        return {**{k: getattr(self, k) for k in self.STATE}, "rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`state_dict` (also reads the attribute dump of checkpoints written before it existed)."""
        for k in self.STATE:
            setattr(self, k, state.get(k) if k == "_prev_limits" else state[k])  # None in checkpoints before it
        rng = state["rng"]
        self.rng.bit_generator.state = rng.bit_generator.state if isinstance(rng, np.random.Generator) else rng

    def _reject(self, samples: Samples, sample_cost: float) -> IterationLog:
        """The last update made the real system much worse: shrink the trust region tenfold and redo the update from
        the previous samples.

        A backtracking step on epsilon, the KL bound of eq. (13). GPS itself
        has none: its trust region only shrinks at the next adaptation, from a
        model refitted to the bad samples. At full joint torques one update can
        throw the arm far from the hole, where the cost expansion and a prior
        filled with those samples may never bring it back. The rejected
        samples go neither into the prior nor into the fit.
        """
        prev_policy, prev_dyn, prev_cost = self._prev
        tr = self.trust_region
        tr.step_mult = max(tr.min_mult, 0.1 * tr.step_mult)
        kl_target = tr.kl_target(self.T)
        error = (
            f"step rejected: sample cost {sample_cost:.3g} > {self.reject_factor:g} x the previous "
            f"{self._prev_sample_cost:.3g}; update redone with step_mult {tr.step_mult:.3g}"
        )
        try:
            res = constrained_update(
                prev_dyn, prev_cost, prev_policy, kl_target, eta=self.eta, limits=self._prev_limits
            )
            self.policy, self.eta = res.policy, res.eta
            kl, converged = res.kl, res.converged
        except QuuNotPositiveDefinite as e:
            self.policy, kl, converged = prev_policy, 0.0, False
            error += f"; that update failed too, previous controller restored: {e}"
        log.warning("trajectory optimizer: %s", error)
        entry = IterationLog(
            len(self.history),
            sample_cost,
            float(samples.success.mean()),
            float("nan"),
            None,
            None,
            tr.step_mult,
            kl_target,
            kl,
            self.eta,
            converged,
            error,
        )
        self.history.append(entry)
        return entry

    def iterate(self) -> IterationLog:
        """Sample :attr:`n_samples` rollouts of the current controller and :meth:`update` from them."""
        return self.update(sample_data(self.env, self.policy, self.n_samples, self.rng, self.reset_seed, self.state_fn))

    def run(self, iterations: int, verbose: bool = False) -> list[IterationLog]:
        """Run ``iterations`` iterations; returns their logs (also in :attr:`history`)."""
        for _ in range(check_int("iterations", iterations, 1)):
            entry = self.iterate()
            if verbose:
                print(entry, flush=True)
        return self.history[-iterations:]

    def evaluate(self, n: int = 5) -> Samples:
        """Rollouts of the current controller (without updating)."""
        return sample_data(self.env, self.policy, n, self.rng, self.reset_seed, self.state_fn)
