"""Guided-DDPG: the paper's Algorithm 1 with eqs. (15)-(16), and the supervision variants of Fig. 5.

The trajectory optimizer of :mod:`gddpg.gps` is a *semi-supervisor*: each
epoch it starts from the actor's behaviour (Alg. 1 line 4), improves it for
N_trajopt KL-constrained sub-iterations (lines 5-10, every sample into R_2),
then samples the final trajectory distribution into R_1 with Q-value targets
(line 11). The actor then explores for N_ddpg rollouts (lines 12-22); at
every step the critic follows eq. (15) and the actor eq. (16), both pulled
toward the supervisor with the weight w_to = c / (c + N_roll) that decays as
the actor's rollouts N_roll accumulate. N_ddpg grows by N_inc per epoch.

Variants (Fig. 5), as flags of the same code (:data:`VARIANTS`):
``critic_guidance=False`` (no critic guidance), ``actor_guidance=False`` (no
policy guidance), both False (DDPG with the supervision data only put in the
replay buffer), and ``trajopt=False`` (pure DDPG on the same schedule).

Every rollout, the supervisor's included, is one row of ``progress.csv`` (the
paper's comparisons count both), with the phase, w_to, eta, KL and trust
region logged; checkpoints hold the supervisor's state as well, so a resumed
run continues exactly.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from gddpg.gps import AssemblyCost, QuadraticCost, Samples, TrajectoryOptimizer, TrustRegion, fit_dynamics, linearize_policy, sample_data, supervision_q_values
from gddpg.gps.cost import SUPERVISOR_L2
from gddpg.gps.dynamics import LinearGaussianDynamics
from gddpg.gps.policy import ActorController, LinearGaussianPolicy
from gddpg.gps.supervision import monte_carlo_q_values
from gddpg.gps.trajopt import STATE_FUNCTIONS, action_std
from gddpg.rl.base import register
from gddpg.rl.buffer import Batch
from gddpg.rl.config import check_number
from gddpg.rl.ddpg import DDPG, DDPGConfig
from gddpg.rl.trainer import Trainer, episode_seed, episode_stats

log = logging.getLogger(__name__)


@dataclass
class GuidedDDPGConfig(DDPGConfig):
    """Guided-DDPG hyperparameters: DDPG's (batch N_dd = 64, |R_2| = 1e6, soft update 0.001) plus Alg. 1's.

    Paper, Sec. IV-A: EP = 100, N_ddpg = 21, N_trajopt = 3, N_inc = 15,
    |R_1| = 2000, N_to = N_dd = 64, c = 1.

    Args:
        epochs: EP, epochs of Alg. 1 (after the last one the actor keeps exploring without supervisor).
        n_ddpg: N_ddpg, actor rollouts in the first epoch (line 12).
        n_inc: N_inc, added to N_ddpg after every epoch (line 23).
        n_trajopt: N_trajopt, trajectory-optimization sub-iterations per epoch (line 5).
        trajopt_samples: rollouts per ``sample_data`` call (not in the paper; GPS's usual 5).
        r1_size: |R_1|, capacity of the supervision buffer (transitions).
        supervision_batch: N_to, supervision samples per update (eqs. 15-16).
        c: decay constant of w_to = c / (c + N_roll).
        critic_guidance: eq. (15)'s supervision term (False: Fig. 5's "w/o critic guidance").
        critic_target: how eq. (15) uses Q^to: "regression" (as printed,
            (Q - Q^to)^2) or "lower_bound" (default, max(0, Q^to - Q)^2).
            Q^to is the value of the supervisor's own policy, so it bounds
            the optimal Q that DDPG's critic estimates from below; see
            :func:`critic_supervision_loss` for what the regression does.
        actor_guidance: eq. (16)'s supervision term (False: "w/o policy guidance").
        trajopt: run the semi-supervisor at all (False: pure DDPG on the same schedule).
        q_method: Q^to of eq. (15): "quadratic" (the supervisor's fitted Q) or "monte_carlo".
        trajopt_noise: std of the exploration noise added to the actor when the
            supervisor samples it, as a fraction of the actuator limits
            (:func:`gddpg.gps.trajopt.action_std`): in torque mode 0.01 is
            1.5 N m on the UR5's first three joints and 0.28 N m on the
            wrist whatever the env's ``torque_scale`` (an action std of 1.0 at
            ``torque_scale=0.01``, 0.01 at the default 1.0); in cartesian
            mode a fraction of ``max_velocity``. It is the covariance that
            :func:`gddpg.gps.linearize_policy` needs for a deterministic
            actor, and it sets how far the KL bound lets each trajectory
            update move the mean. Until issue 12 this was in action units
            with default 1.0: at full torque a 150 N m std, with which the
            supervisor seated no sample (README, "Guided-DDPG, measured").
        trajopt_l2: the quadratic point term of the supervisor's cost, 1/m
            (:class:`gddpg.gps.AssemblyCost` ``l2``; 0 is the paper's cost as
            printed). It shapes only what the trajectory optimizer minimizes:
            Q^to is computed on the paper's cost, in the critic's reward scale.
        base_kl_step: the trust region's base KL step per time step (GPS reference: 0.2).
        noise_sigma: the actor's exploration noise (DDPG's OU σ, normalized action
            units), 0.01 here, not DDPG's 0.2: at full joint torques 0.2 is a
            30 N m std that throws the arm (a zero actor with it moved the brick
            a median 0.96 m; every supervisor epoch after the first then started
            from a discarded arm, cost 131-140 against 1.5 at the start), and
            0.01 is the std the supervisor assumes for the actor when it
            linearizes it (``trajopt_noise`` at ``torque_scale=1``). The gentle
            regime's shipped runs used 0.2 (``--noise-sigma 0.2``).
        supervisor_state: the supervisor's state, a key of
            :data:`gddpg.gps.trajopt.STATE_FUNCTIONS`: "point-velocities"
            (default: GPS's end-effector point velocities added; trajectory
            optimization alone then reached 90 % seated in a median 55
            rollouts over 5 seeds, against 130 without them, README
            "The supervisor at full joint torques"), "no-wrench", or
            "full" (the wrench kept, as the paper does; measured here, linear
            models of contact forces blow up over the horizon, see
            :func:`gddpg.gps.trajopt.state_without_wrench`).
    """

    learning_starts: int = 0  # actor env steps of uniform random actions first; Alg. 1 has none (R_2 starts with the supervisor's samples)
    noise_sigma: float = 0.01
    epochs: int = 100
    n_ddpg: int = 21
    n_inc: int = 15
    n_trajopt: int = 3
    trajopt_samples: int = 5
    r1_size: int = 2000
    supervision_batch: int = 64
    c: float = 1.0
    critic_guidance: bool = True
    critic_target: str = "lower_bound"
    actor_guidance: bool = True
    trajopt: bool = True
    q_method: str = "quadratic"
    trajopt_noise: float = 0.01
    trajopt_l2: float = SUPERVISOR_L2
    base_kl_step: float = 0.2
    supervisor_state: str = "point-velocities"

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GuidedDDPGConfig:
        """As :meth:`AgentConfig.from_dict`; a checkpoint's ``wrench_in_state`` (before ``supervisor_state``) is read as that."""
        d = dict(d)
        if "wrench_in_state" in d:
            d["supervisor_state"] = "full" if d.pop("wrench_in_state") else "no-wrench"
        return super().from_dict(d)

    def validate(self) -> None:
        super().validate()
        for name in ("epochs", "n_ddpg", "n_inc"):
            check_number(name, getattr(self, name), 0, 1 << 30, integer=True)
        check_number("n_trajopt", self.n_trajopt, 1, 1000, integer=True)
        check_number("trajopt_samples", self.trajopt_samples, 2, 10000, integer=True)
        check_number("r1_size", self.r1_size, 1, 1 << 31, integer=True)
        check_number("supervision_batch", self.supervision_batch, 1, 1 << 20, integer=True)
        check_number("c", self.c, 0.0, 1e12)
        check_number("trajopt_noise", self.trajopt_noise, 0.0, 10.0, lo_open=True)
        check_number("trajopt_l2", self.trajopt_l2, 0.0, 1e9)
        check_number("base_kl_step", self.base_kl_step, 0.0, 1e6, lo_open=True)
        if self.critic_target not in CRITIC_TARGETS:
            raise ValueError(f"critic_target must be one of {', '.join(CRITIC_TARGETS)}; got {self.critic_target!r}")
        if self.supervisor_state not in STATE_FUNCTIONS:
            raise ValueError(f"supervisor_state must be one of {', '.join(STATE_FUNCTIONS)}; got {self.supervisor_state!r}")
        if self.q_method not in ("quadratic", "monte_carlo"):
            raise ValueError(f"q_method must be one of quadratic, monte_carlo; got {self.q_method!r}")


CRITIC_TARGETS = ("lower_bound", "regression")

# Fig. 5's supervision variants: config overrides of guided-DDPG.
VARIANTS: dict[str, dict[str, Any]] = {
    "guided-ddpg": {},
    "no-critic-guidance": {"critic_guidance": False},
    "no-actor-guidance": {"actor_guidance": False},
    "ddpg-supervision-in-replay": {"critic_guidance": False, "actor_guidance": False},
    "ddpg-schedule": {"trajopt": False},
    "critic-regression": {"critic_target": "regression"},  # eq. (15) exactly as printed
}


def supervision_weight(c: float, n_roll: int) -> float:
    """w_to = c / (c + N_roll) (Sec. III); 1 at the first actor rollout, 0 when c = 0."""
    return c / (c + n_roll) if c + n_roll > 0 else 0.0


class SupervisionBuffer:
    """R_1: the semi-supervisor's (s_i, a_i, Q_i^to), a FIFO of fixed capacity sampled uniformly."""

    def __init__(self, obs_dim: int, act_dim: int, capacity: int):
        self.capacity = int(capacity)
        self.obs = torch.empty((capacity, obs_dim))
        self.act = torch.empty((capacity, act_dim))
        self.q = torch.empty(capacity)
        self.pos = self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs: np.ndarray, act: np.ndarray, q: np.ndarray) -> None:
        """Add n transitions: ``obs`` (n, dO), ``act`` (n, dU), ``q`` (n,) (finite and within float32, else ValueError and nothing added)."""
        q = np.asarray(q, dtype=float)
        bad = ~np.isfinite(q) | (np.abs(q) > np.finfo(np.float32).max)
        if bad.any():
            raise ValueError(f"supervision values must be finite float32 numbers; {int(bad.sum())} of {q.size} are not (e.g. {q[bad][0]:.3g})")
        for o, a, v in zip(obs, act, q, strict=True):
            self.obs[self.pos] = torch.as_tensor(o, dtype=torch.float32)
            self.act[self.pos] = torch.as_tensor(a, dtype=torch.float32)
            self.q[self.pos] = float(v)
            self.pos = (self.pos + 1) % self.capacity
            self.size = min(self.size + 1, self.capacity)

    def sample(self, n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        idx = torch.randint(0, self.size, (n,))
        return self.obs[idx], self.act[idx], self.q[idx]

    def state_dict(self) -> dict[str, Any]:
        n = self.size
        return {"pos": self.pos, "size": n, "obs": self.obs[:n].clone(), "act": self.act[:n].clone(), "q": self.q[:n].clone()}

    def load_state_dict(self, s: dict[str, Any]) -> None:
        n = s["size"]
        self.obs[:n], self.act[:n], self.q[:n] = s["obs"], s["act"], s["q"]
        self.pos, self.size = int(s["pos"]), int(n)


def stationary_tail(cost: QuadraticCost, gamma: float) -> QuadraticCost:
    """The cost with its final-state term charged as if the last state persisted forever (x 1/(1 - gamma)).

    The critic learns a stationary, infinite-horizon discounted Q (the
    observation has no clock, and the replay buffer bootstraps through the
    time limit), while the supervisor's backward pass ends at T: its Q^to
    falls toward zero near the horizon wherever the part is, and regressing
    the critic onto that (measured: lego-2x2, cartesian mode) drags the
    critic's values in the supervisor's region below its own estimates and
    drives the actor away. Charging the final cost 1/(1 - gamma) times makes
    Q^to the discounted value of staying where the rollout ended, the same
    quantity the critic's time-limit bootstrap assumes.
    """
    k = 1.0 / (1.0 - gamma) if gamma < 1.0 else float(cost.T)
    return dataclasses.replace(cost, C_final=cost.C_final * k, c_final=cost.c_final * k, const_final=cost.const_final * k)


ABSURD_Q_FACTOR = 100.0  # a Q^to this many times beyond the largest Monte Carlo value of its samples is rejected


def closed_loop_growth(dynamics: LinearGaussianDynamics, policy: LinearGaussianPolicy) -> tuple[float, int]:
    """Largest spectral radius over t of the fitted closed loop A_t + B_t K_t, and its t.

    A quadratic value function propagated through the closed loop grows like
    the product of these matrices squared; a radius well above 1 at many
    steps makes the backward pass of :func:`gddpg.gps.reward_q_function` explode.

    Args:
        dynamics: fitted dynamics (F_t = [A_t, B_t]).
        policy: the controller (gains K_t).
    """
    dX = dynamics.dX
    radii = [float(np.max(np.abs(np.linalg.eigvals(dynamics.F[t][:, :dX] + dynamics.F[t][:, dX:] @ policy.K[t])))) for t in range(dynamics.T)]
    t = int(np.argmax(radii))
    return radii[t], t


def implausible_supervision(q: np.ndarray, rewards: np.ndarray, gamma: float, dynamics: LinearGaussianDynamics | None = None, policy: LinearGaussianPolicy | None = None) -> str | None:
    """Why the supervision values ``q`` (N, T) cannot be used, or None when they can.

    Rejected: a non-finite value, or one more than :data:`ABSURD_Q_FACTOR`
    times the largest magnitude of the samples' own discounted returns (with
    the stationary tail; at least 1). Measured (issue 12: full torque,
    ``trajopt_noise`` 0.01 in action units, rollout 273): the fitted
    quadratic Q reached -7e147 where the real return was -24, and the float32
    buffer could not hold it. The cause is named in the message when
    ``dynamics`` and ``policy`` are given: the closed loop of the final
    controller's gains under the model fitted to its 5 samples.

    Args:
        q: the values, (N, T).
        rewards: the samples' rewards, (N, T).
        gamma: the critic's discount (< 1).
        dynamics, policy: for the diagnosis (optional).
    """
    q = np.asarray(q, float)
    mc = monte_carlo_q_values(np.asarray(rewards, float), gamma, stationary_tail=gamma < 1.0)
    bound = ABSURD_Q_FACTOR * max(1.0, float(np.max(np.abs(mc))))
    finite = np.isfinite(q)
    if finite.all() and float(np.max(np.abs(q))) <= bound:
        return None
    worst = float(q[finite][np.argmax(np.abs(q[finite]))]) if finite.any() else float("nan")
    what = (
        f"{int((~finite).sum())} non-finite Q^to values" if not finite.all() else f"Q^to reached {worst:.3g}, beyond {ABSURD_Q_FACTOR:g} x the largest Monte Carlo value {bound / ABSURD_Q_FACTOR:.3g}"
    )
    why = ""
    if dynamics is not None and policy is not None:
        try:
            radius, t = closed_loop_growth(dynamics, policy)
            why = f" (the fitted closed loop A_t + B_t K_t has spectral radius up to {radius:.3g}, at t={t}: the model does not hold the final controller's gains)"
        except np.linalg.LinAlgError:
            why = ""
    return what + why


# ----- the guided losses, eqs. (15)-(16) ------------------------------------------
def critic_supervision_loss(q_sup: torch.Tensor, q_to: torch.Tensor, target: str = "lower_bound") -> torch.Tensor:
    """Eq. (15)'s second term, (1/N_to) sum_i (Q_phi(s_i, a_i) - Q_i^to)^2, or its one-sided form.

    ``target="regression"`` is the term as printed. ``"lower_bound"`` keeps
    only the part where the critic is below Q^to, max(0, Q^to - Q)^2: Q^to is
    what the supervisor's own policy earns after (s_i, a_i), and DDPG's critic
    estimates the optimal Q, which is at least that. Measured (lego-2x2,
    torque mode, seed 0, first epoch): the bootstrapped critic still sits
    near 0 (soft target updates of 0.001) while Q^to is about -2, so the
    regression pulls Q down at the supervisor's actions only; the critic then
    rates the actor's own actions above the supervisor's (Q(s_i, u(s_i))
    -0.6 against Q(s_i, a_i) -1.0) and the actor is driven away from them.
    """
    if target == "regression":
        return F.mse_loss(q_sup, q_to)
    return (torch.relu(q_to - q_sup) ** 2).mean()


def actor_supervision_loss(u_sup: torch.Tensor, a_sup: torch.Tensor) -> torch.Tensor:
    """Eq. (16)'s second term: (1/N_to) sum_i ||u_theta(s_i) - a_i||^2."""
    return ((u_sup - a_sup) ** 2).sum(dim=1).mean()


@register("guided-ddpg")
class GuidedDDPG(DDPG):
    """DDPG whose critic and actor are also pulled toward the semi-supervisor (eqs. 15-16).

    Eq. (15): min_phi (1/N_dd) sum_j (y_j - Q_phi(s_j, a_j))^2 + w_to (1/N_to) sum_i (Q_phi(s_i, a_i) - Q_i^to)^2;
    by default only where Q_phi < Q_i^to (``critic_target="lower_bound"``, see
    :func:`critic_supervision_loss`; the variant "critic-regression" is the equation as printed).

    Eq. (16), sign corrected: as printed it reads argmax_theta of Q + w_to ||u - a||^2,
    which would push the actor *away* from the supervisor's actions; the
    supervision must pull it toward them, so this implements
    max_theta (1/N_dd) sum_j Q(s_j, u_theta(s_j)) - w_to (1/N_to) sum_i ||u_theta(s_i) - a_i||^2.

    The update is DDPG's (:meth:`DDPG.update`, eqs. 2-5) with these two loss
    terms added; :meth:`guided_update` sets the supervision batch and w_to
    for it. With w_to = 0 (or no batch) it is exactly DDPG's update.
    """

    config_cls = GuidedDDPGConfig
    loss_names = (*DDPG.loss_names, "critic_supervision", "actor_supervision")

    def __init__(self, obs_dim: int, act_dim: int, config: GuidedDDPGConfig | None = None, seed: int = 0):
        super().__init__(obs_dim, act_dim, GuidedDDPGConfig() if config is None else config, seed)
        self._supervision: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None
        self._w_to = 0.0
        self._extra: dict[str, torch.Tensor] = {}

    def critic_loss(self, batch: Batch, y: torch.Tensor) -> torch.Tensor:
        loss = super().critic_loss(batch, y)  # eq. (2), the first term of eq. (15)
        if self._supervision is not None and self.config.critic_guidance and self._w_to > 0:
            obs, act, q_to = self._supervision
            sup = critic_supervision_loss(self.critic(obs, act), q_to, self.config.critic_target)
            self._extra["critic_supervision"] = sup.detach()
            loss = loss + self._w_to * sup
        return loss

    def actor_loss(self, batch: Batch) -> torch.Tensor:
        loss = super().actor_loss(batch)  # eq. (3) as a loss: -mean Q
        if self._supervision is not None and self.config.actor_guidance and self._w_to > 0:
            obs, act, _ = self._supervision
            sup = actor_supervision_loss(self.actor(obs), act)
            self._extra["actor_supervision"] = sup.detach()
            loss = loss + self._w_to * sup
        return loss

    def guided_update(self, batch: Batch, supervision: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None, w_to: float) -> dict[str, torch.Tensor]:
        """Alg. 1 lines 19-20: critic by eq. (15), actor by eq. (16), targets by eq. (5).

        Args:
            batch: N_dd transitions from R_2.
            supervision: N_to samples (s_i, a_i, Q_i^to) from R_1, or None.
            w_to: the supervision weight of this rollout.
        """
        self._supervision, self._w_to, self._extra = supervision, float(w_to), {}
        try:
            out = self.update(batch)
        finally:
            self._supervision = None
        out.update(self._extra)
        return out


@dataclass
class Schedule:
    """Where Alg. 1 is: epoch, stage ("trajopt" sub-iteration, "final" sampling, or "ddpg"), and counters."""

    epoch: int = 0
    stage: str = "trajopt"
    iteration: int = 0  # trajopt sub-iteration (line 5)
    done_in_stage: int = 0  # rollouts already taken in this stage
    n_ddpg: int = 21  # N_ddpg of this epoch
    n_roll: int = 0  # the actor's rollouts so far (w_to's N_roll)


class GuidedTrainer(Trainer):
    """The training loop of :class:`GuidedDDPG`: Alg. 1's schedule, one rollout at a time.

    Same arguments as :class:`gddpg.rl.trainer.Trainer`. The env must have
    fixed-length episodes (the assembly env's default,
    ``terminate_on_success=False``): trajectory optimization needs them.
    """

    EXTRA_COLUMNS = ("phase", "epoch", "w_to", "trajopt_cost", "trajopt_success", "eta", "kl", "kl_target", "step_mult", "supervision_error")

    def __init__(self, *args: Any, **kwargs: Any):
        super().__init__(*args, **kwargs)
        c: GuidedDDPGConfig = self.config
        self.columns += list(self.EXTRA_COLUMNS)
        self.r1 = SupervisionBuffer(self.scaling.obs_dim, self.scaling.act_dim, c.r1_size)
        self.schedule = Schedule(n_ddpg=c.n_ddpg, stage="trajopt" if c.trajopt and c.epochs > 0 else "ddpg")
        seed = self.train_config.seed
        self.state_fn = STATE_FUNCTIONS[c.supervisor_state]
        self.gps = (
            TrajectoryOptimizer(
                self.env, n_samples=c.trajopt_samples, cost_model=AssemblyCost(l2=c.trajopt_l2), trust_region=TrustRegion(base_kl_step=c.base_kl_step), seed=seed, state_fn=self.state_fn
            )
            if c.trajopt
            else None
        )
        self.noise_cov = np.diag(action_std(self.env, c.trajopt_noise) ** 2)  # trajopt_noise in action units^2
        self.gps_rng = np.random.default_rng([seed, 11])
        self.pending: list[Samples] = []  # this stage's supervisor rollouts so far
        self.supervisor_steps = 0  # env steps of the supervisor's rollouts (learning_starts does not count them)
        self.w_to = 0.0  # the supervision weight of the current actor rollout

    # ----- the two kinds of rollout --------------------------------------------------
    def run_rollout(self) -> dict[str, Any]:
        s = self.schedule
        row = self._actor_rollout() if s.stage == "ddpg" else self._supervisor_rollout()
        row.update(phase=s.stage if s.stage != "trajopt" else f"trajopt{s.iteration}", epoch=s.epoch)
        self._advance()
        return row

    def _actor_rollout(self) -> dict[str, Any]:
        """Lines 13-21: one exploration rollout of the actor (the base loop), an update at every step."""
        c, s = self.config, self.schedule
        self.w_to = supervision_weight(c.c, s.n_roll) if self.gps is not None and s.epoch < c.epochs else 0.0  # line 15
        s.n_roll += 1
        row = Trainer.run_rollout(self)
        row["w_to"] = self.w_to
        return row

    def warming_up(self) -> bool:
        # learning_starts counts the actor's own steps, not the supervisor's
        return self.env_steps - self.supervisor_steps < self.config.learning_starts

    def update_agent(self) -> dict[str, torch.Tensor]:
        """Lines 18-20: N_dd transitions from R_2, N_to from R_1, eqs. (15), (16) and (5)."""
        c = self.config
        sup = self.r1.sample(c.supervision_batch) if len(self.r1) and self.w_to > 0 else None
        return self.agent.guided_update(self.buffer.sample(c.batch_size), sup, self.w_to)

    def _supervisor_rollout(self) -> dict[str, Any]:
        """Lines 6 and 11: one rollout of the supervisor's current controller, into R_2."""
        c, sc = self.config, self.scaling
        controller = self._controller()
        S = sample_data(self.env, controller, 1, self.gps_rng, reset_seed=episode_seed(self.train_config.seed, 0, self.rollout), state_fn=self.state_fn)
        T = S.U.shape[1]
        for t in range(T):  # R_2 <- R_2 u S (lines 6 and 11); fixed horizon: truncation, never termination
            self.buffer.add(sc.obs(S.obs[0, t]), S.U[0, t], S.R[0, t], sc.obs(S.obs[0, t + 1]), False, t == T - 1)
        self.env_steps += T
        self.supervisor_steps += T
        self.pending.append(S)
        row: dict[str, Any] = {"rollout": self.rollout + 1, "env_steps": self.env_steps, "updates": self.agent.updates, "length": T, "success": bool(S.success[0]), "return": float(S.R[0].sum())}
        row.update(episode_stats(S.finals[0]))  # peak force and speed, and a protective-stop crossing, as for the actor's rollouts
        if len(self.pending) == c.trajopt_samples:
            row.update(self._finish_stage())
        return row

    def _controller(self):
        s = self.schedule
        if s.stage == "trajopt" and s.iteration == 0:  # line 4: p_prev <- u_theta (with exploration noise)
            return ActorController(self._actor_mean, self.noise_cov)
        return self.gps.policy  # p_prev <- p (line 9), or the final p (line 11)

    def _actor_mean(self, obs: np.ndarray) -> np.ndarray:
        return self.scaling.action(self.agent.act(self.scaling.obs(obs), deterministic=True))

    def _finish_stage(self) -> dict[str, Any]:
        """After N samples: a trajectory update (lines 7-9), or R_1's supervision targets (line 11)."""
        c, s = self.config, self.schedule
        S = _concat(self.pending)
        self.pending = []
        if s.stage == "trajopt":
            reference = None
            if s.iteration == 0:  # line 8: p_hat <- linearize_policy(u_theta, S)
                with torch.no_grad():
                    mean = self.agent.actor(torch.as_tensor(self.scaling.obs(S.obs[:, :-1].reshape(-1, S.obs.shape[2])), dtype=torch.float32)).numpy()
                actions = np.clip(mean.astype(float), -1.0, 1.0).reshape(S.U.shape)
                reference = linearize_policy(S.X[:, :-1], actions, self.noise_cov)
            entry = self.gps.update(S, reference=reference, adapt=s.iteration > 0)  # line 9
            return {"trajopt_cost": entry.sample_cost, "trajopt_success": entry.success_rate, "eta": entry.eta, "kl": entry.kl, "kl_target": entry.kl_target, "step_mult": entry.step_mult}
        # line 11: R_1 <- (s, a, Q^to) of the final trajectory distribution p
        dynamics, cost = None, None
        if c.q_method == "quadratic":
            if self.gps.prior is not None:
                self.gps.prior.update(S.X, S.U)
            # Q^to on the paper's cost (the critic's reward scale), not the supervisor's shaped one
            paper_cost = dataclasses.replace(self.gps.cost_model, l2=0.0) if isinstance(self.gps.cost_model, AssemblyCost) else self.gps.cost_model
            dynamics, cost = fit_dynamics(S.X, S.U, self.gps.prior), stationary_tail(paper_cost.expand(S.X, S.U), c.gamma)
        q = supervision_q_values(S, c.q_method, dynamics, cost, self.gps.policy, discount=c.gamma, stationary_tail=True)
        row = {"trajopt_cost": float(-S.returns.mean()), "trajopt_success": float(S.success.mean())}
        error = implausible_supervision(q, S.R, c.gamma, dynamics, self.gps.policy)
        if error is not None:
            # a failure of this epoch's supervision, not of the run: R_1 keeps its earlier targets
            message = f"epoch {s.epoch}: supervision skipped, R_1 not updated: {error}"
            log.warning("guided-DDPG %s", message)
            row["supervision_error"] = message
            return row
        obs = self.scaling.obs(S.obs[:, :-1].reshape(-1, S.obs.shape[2]))
        self.r1.add(obs, S.U.reshape(-1, S.U.shape[2]), q.reshape(-1))
        return row

    def _advance(self) -> None:
        """Move the schedule on by one rollout (Alg. 1's loops)."""
        c, s = self.config, self.schedule
        s.done_in_stage += 1
        if s.stage == "trajopt" and s.done_in_stage == c.trajopt_samples:
            s.iteration, s.done_in_stage = s.iteration + 1, 0
            if s.iteration == c.n_trajopt:
                s.stage, s.iteration = "final", 0
        elif s.stage == "final" and s.done_in_stage == c.trajopt_samples:
            s.stage, s.done_in_stage = "ddpg", 0
        elif s.stage == "ddpg" and s.done_in_stage == s.n_ddpg and self.gps is not None and s.epoch < c.epochs:
            s.epoch, s.n_ddpg, s.done_in_stage = s.epoch + 1, s.n_ddpg + c.n_inc, 0  # line 23
            if s.epoch < c.epochs:
                s.stage = "trajopt"

    # ----- checkpoints ------------------------------------------------------------
    def state_dict(self, interrupted: bool = False) -> dict[str, Any]:
        state = super().state_dict(interrupted)
        gps = None if self.gps is None else {k: v for k, v in vars(self.gps).items() if k not in ("env", "state_fn")}
        state["guided"] = {
            "r1": self.r1.state_dict(),
            "schedule": vars(self.schedule).copy(),
            "gps": gps,
            "gps_rng": self.gps_rng.bit_generator.state,
            "pending": self.pending,
            "supervisor_steps": self.supervisor_steps,
        }
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        g = state["guided"]
        self.r1.load_state_dict(g["r1"])
        self.schedule = Schedule(**g["schedule"])
        if self.gps is not None:
            vars(self.gps).update(g["gps"])
        self.gps_rng.bit_generator.state = g["gps_rng"]
        self.pending = list(g["pending"])
        self.supervisor_steps = int(g["supervisor_steps"])


GuidedDDPG.trainer_cls = GuidedTrainer


def _concat(samples: list[Samples]) -> Samples:
    return Samples(*(np.concatenate([getattr(s, k) for s in samples]) for k in ("X", "U", "obs", "R", "success")), [f for s in samples for f in s.finals])


__all__ = [
    "ABSURD_Q_FACTOR",
    "CRITIC_TARGETS",
    "VARIANTS",
    "GuidedDDPG",
    "GuidedDDPGConfig",
    "GuidedTrainer",
    "Schedule",
    "SupervisionBuffer",
    "actor_supervision_loss",
    "closed_loop_growth",
    "critic_supervision_loss",
    "implausible_supervision",
    "supervision_weight",
]
