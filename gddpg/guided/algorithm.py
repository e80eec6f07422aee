"""Alg. 1 of the paper as a training loop: :meth:`GuidedTrainer.epoch` is its outline, one call per line.

Each epoch (line 3) the semi-supervisor of :mod:`gddpg.gps` starts from the
actor (line 4) and improves its trajectory distribution for N_trajopt
KL-bounded sub-iterations (lines 5-10: ``collect_samples``, ``fit_dynamics``,
``linearize_actor``, the trajectory update; every sample into R_2), then
samples the final distribution into R_1 with Q^to targets (line 11). The
actor then explores for N_ddpg rollouts (lines 12-22), updated by eqs.
(15)-(16) (:meth:`GuidedDDPG.update`) at every step, and N_ddpg grows by
N_inc (line 23). Every rollout, the supervisor's included, is one CSV row.
With the env's protective stop on, the supervisor's rollouts meet a soft
stop: the trajectory optimizer needs fixed-length samples, so each runs its
whole horizon with the limits only monitored, and R_2 keeps it up to the
crossing, charged there as a stop would be (``info["protective_stop"]["charge"]``)
and terminal; its row counts the stop and the charged return.
:meth:`~GuidedTrainer.epoch` holds the loops' bounds and moves the
:class:`Schedule` on past each one; the rollouts count themselves in it.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Generator, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from gddpg.gps import AssemblyCost, Samples, TrajectoryOptimizer, TrustRegion, linearize_policy, sample_data
from gddpg.gps.cost import QuadraticCost
from gddpg.gps.dynamics import LinearGaussianDynamics
from gddpg.gps.policy import ActorController, LinearGaussianPolicy, ResidualActorController
from gddpg.gps.supervision import monte_carlo_q_values
from gddpg.gps.trajopt import Controller
from gddpg.guided.agent import GuidedDDPG
from gddpg.guided.buffer import SupervisionBuffer
from gddpg.guided.config import GuidedDDPGConfig
from gddpg.guided.losses import supervision_weight
from gddpg.rl.episodes import episode_seed, episode_stats
from gddpg.rl.scaling import policy_fn
from gddpg.rl.trainer import Trainer
from gddpg.sim.cost import ACTION_WEIGHT
from gddpg.sim.layout import STATE_POINT_ERRORS
from gddpg.sim.supervisor import STATE_FUNCTIONS, action_std

log = logging.getLogger(__name__)


@dataclass
class Schedule:
    """Where Alg. 1 is, between two rollouts: the next rollout's epoch, stage and counters.

    The stage is a "trajopt" sub-iteration (lines 5-10), the "final" sampling
    (line 11), or the actor's "ddpg" rollouts (lines 12-22, and every rollout
    after the last epoch). Each rollout counts itself (``done_in_stage``, and
    the actor's ``n_roll``); :meth:`GuidedTrainer.epoch` moves the stage on
    with :meth:`next_iteration`, :meth:`start_actor` and :meth:`next_epoch`.
    """

    epoch: int = 0
    stage: str = "trajopt"
    iteration: int = 0  # trajopt sub-iteration (line 5), from 0
    done_in_stage: int = 0  # rollouts already taken in this stage
    n_ddpg: int = 21  # N_ddpg of this epoch
    n_roll: int = 0  # the actor's rollouts so far (w_to's N_roll)

    @property
    def phase(self) -> str:
        """The stage as the CSV's ``phase`` column names it ("trajopt0", "trajopt1", ..., "final", "ddpg")."""
        return f"trajopt{self.iteration}" if self.stage == "trajopt" else self.stage

    def next_iteration(self, n_trajopt: int) -> None:
        """Line 5: on to the next sub-iteration, or after the last of ``n_trajopt`` to the final sampling (line 11)."""
        self.iteration, self.done_in_stage = self.iteration + 1, 0
        if self.iteration == n_trajopt:
            self.stage, self.iteration = "final", 0

    def start_actor(self) -> None:
        """Line 12: after the final sampling, the actor's N_ddpg rollouts."""
        self.stage, self.done_in_stage = "ddpg", 0

    def next_epoch(self, n_inc: int, epochs: int) -> None:
        """Line 23, N_ddpg += ``n_inc``, then line 3: the next epoch's first sub-iteration, or after ``epochs`` the
        actor alone."""
        self.epoch, self.n_ddpg, self.done_in_stage = self.epoch + 1, self.n_ddpg + n_inc, 0
        if self.epoch < epochs:
            self.stage = "trajopt"


class GuidedTrainer(Trainer):
    """The training loop of :class:`GuidedDDPG`: Alg. 1, one CSV row per rollout (the supervisor's included).

    Same arguments as :class:`gddpg.rl.trainer.Trainer`. The env must have
    fixed-length episodes (the assembly env's default,
    ``terminate_on_success=False``): trajectory optimization needs them.

    :meth:`epoch` is Alg. 1's outline; it is a generator that yields each
    rollout's row once :attr:`schedule` stands at the next rollout, and reads
    where it is from :attr:`schedule` and :attr:`pending` only, so a
    checkpoint taken between any two rollouts (inside a supervisor stage too)
    resumes it exactly.
    """

    EXTRA_COLUMNS = (
        "phase",
        "epoch",
        "w_to",
        "trajopt_cost",
        "trajopt_success",
        "eta",
        "kl",
        "kl_target",
        "step_mult",
        "supervision_error",
        "q_to",
        "q_mc",
        "q_fresh",
    )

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
                self.env,
                AssemblyCost(STATE_POINT_ERRORS, ACTION_WEIGHT, l2=c.trajopt_l2),
                n_samples=c.trajopt_samples,
                trust_region=TrustRegion(base_kl_step=c.base_kl_step),
                seed=seed,
                state_fn=self.state_fn,
            )
            if c.trajopt
            else None
        )
        self.noise_cov = np.diag(action_std(self.env, c.trajopt_noise) ** 2)  # trajopt_noise in action units^2
        self.gps_rng = np.random.default_rng([seed, 11])
        self.pending: list[Samples] = []  # this stage's supervisor rollouts so far
        self.supervisor_steps = 0  # env steps of the supervisor's rollouts (learning_starts does not count them)
        self.p_hat: LinearGaussianPolicy | None = None  # this epoch's linearized actor (line 8)
        self._rows = self.algorithm()

    def run_rollout(self) -> dict[str, Any]:
        """The next rollout of Alg. 1 (:meth:`algorithm`), the supervisor's or the actor's, and its CSV row."""
        return next(self._rows)

    # ----- Alg. 1 ------------------------------------------------------------------
    def algorithm(self) -> Iterator[dict[str, Any]]:
        """Alg. 1: EP epochs (line 3), then the actor explores on alone; yields one row per rollout."""
        while self.gps is not None and self.schedule.epoch < self.config.epochs:  # line 3: for epoch = 1..EP
            yield from self.epoch()
        while True:  # after the last epoch (or with trajopt=False): DDPG, w_to = 0
            yield self.actor_rollout(0.0)

    def epoch(self) -> Iterator[dict[str, Any]]:
        """One epoch of Alg. 1 (lines 4-23), from where :attr:`schedule` stands; yields one row per rollout.

        Each row is yielded once the schedule stands at the next rollout
        (the loops' ends included), where a checkpoint may be taken.
        """
        c, s = self.config, self.schedule
        while s.stage == "trajopt":  # line 5: for i = 1..N_trajopt (s.iteration = i - 1)
            from_actor = self.from_actor()
            p_prev = (
                self.actor_controller() if from_actor else self.supervisor_controller()
            )  # line 4: p_prev <- u_theta; later p_prev <- p
            S, row = yield from self.collect_samples(
                p_prev
            )  # line 6: S <- sample_data(p_prev); line 10: R_2 <- R_2 u S
            model = self.fit_dynamics(S)  # line 7: fit_dynamics(S)
            p_hat = (
                self.linearize_actor(S) if from_actor else None
            )  # line 8: p_hat <- linearize_policy(u_theta, S); later p_prev itself
            row.update(self.update_trajectory(S, p_hat, model))  # line 9: p <- the KL-bounded update from p_hat
            s.next_iteration(c.n_trajopt)
            yield row
        if s.stage == "final":
            S, row = yield from self.collect_samples(
                self.supervisor_controller()
            )  # line 11: S <- sample_data(p), into R_2
            row.update(self.insert_supervision(S))  # line 11: R_1 <- R_1 u (s, a, Q^to)
            s.start_actor()
            yield row
        for k in range(s.done_in_stage, s.n_ddpg):  # line 12: N_ddpg rollouts (from the first not yet taken)
            row = self.actor_rollout(supervision_weight(c.c, s.n_roll))  # lines 13-22, w_to of line 15
            if k == s.n_ddpg - 1:
                s.next_epoch(c.n_inc, c.epochs)  # line 23: N_ddpg += N_inc
            yield row

    # ----- the steps of Alg. 1 -----------------------------------------------------
    def collect_samples(
        self, controller: Controller
    ) -> Generator[dict[str, Any], None, tuple[Samples, dict[str, Any]]]:
        """Line 6, S <- sample_data(p_prev): N rollouts of ``controller``, each into R_2 and a CSV row.

        Yields the rows of all but the last rollout; returns the N samples
        and the last rollout's row, which the caller yields once the stage's
        result is in it.
        """
        while True:
            S, row = self.supervisor_rollout(controller)
            self.pending.append(S)
            if len(self.pending) == self.config.trajopt_samples:
                S, self.pending = _concat(self.pending), []
                return S, row
            yield row

    def supervisor_rollout(self, controller: Controller) -> tuple[Samples, dict[str, Any]]:
        """One rollout of a supervisor controller into R_2 (lines 6 and 11), counted in :attr:`schedule`, and its row.

        Args:
            controller: what the rollout executes (:meth:`actor_controller` or :meth:`supervisor_controller`).
        """
        sc, s = self.scaling, self.schedule
        S = self.sample_supervisor(controller, self.gps_rng, episode_seed(self.train_config.seed, 0, self.rollout))
        stop_on = bool(getattr(self.env.unwrapped, "protective_stop", False))
        stop = S.finals[0].get("protective_stop") if stop_on else None
        T = S.U.shape[1] if stop is None else int(stop["step"])  # with the stop on, R_2 keeps the sample to its stop
        rewards = S.R[0, :T].astype(float)
        if stop is not None:
            rewards[-1] -= stop["charge"]
        for t in range(T):  # R_2 <- R_2 u S (lines 6 and 11); fixed horizon: truncation; a stop: termination
            last = t == T - 1
            self.buffer.add(
                sc.obs(S.obs[0, t]), S.U[0, t], rewards[t], sc.obs(S.obs[0, t + 1]), last and stop is not None, last
            )
        self.env_steps += T
        self.supervisor_steps += T
        row: dict[str, Any] = {
            "rollout": self.rollout + 1,
            "env_steps": self.env_steps,
            "updates": self.agent.updates,
            "length": T,
            "success": bool(S.success[0]) and stop is None,
            "return": float(rewards.sum()),
        }
        row.update(
            episode_stats(S.finals[0])
        )  # peak force and speed, and a protective-stop crossing, as for the actor's rollouts
        row.update(phase=s.phase, epoch=s.epoch)
        s.done_in_stage += 1
        return S, row

    def sample_supervisor(self, controller: Controller, rng: np.random.Generator, reset_seed: int) -> Samples:
        """One rollout of ``controller`` as the supervisor's rollouts run: inside the actor's range once it is set,
        with the protective stop soft (monitored, the whole horizon run).

        Args:
            controller: what the rollout executes.
            rng: the controller's noise.
            reset_seed: the env's reset seed.
        """
        bound = self.supervisor_bound()
        env = self.env.unwrapped
        stop_on = bool(getattr(env, "protective_stop", False))
        if stop_on:
            env.protective_stop = False  # a soft stop: the optimizer needs the whole horizon (module docstring)
        try:
            return sample_data(self.env, controller, 1, rng, reset_seed, self.state_fn, action_bound=bound)
        finally:
            if stop_on:
                env.protective_stop = True

    def supervisor_bound(self) -> np.ndarray | None:
        """The range the supervisor's rollouts run in: the actor's, once set, with ``supervisor_action_bound``; else
        None (the env's whole box).

        A linear-Gaussian controller fitted to a bounded actor (line 8) extrapolates past that range off its
        samples, and at full torques that throws the arm.
        """
        return self.agent.action_range() if self.config.supervisor_action_bound > 0 and self.actor_range_set() else None

    def fresh_value(self, n: int) -> float:
        """The mean discounted return at t = 0 of ``n`` fresh rollouts of the final controller (line 11's p), with
        the stationary tail Q^to has: what Q^to(s_0) estimates, measured.

        A check only: its rollouts go into no buffer, and their noise and reset seeds are a stream of their own
        (evaluation's is 1, training's 0), so the run's own rollouts are the same with and without it.

        Args:
            n: rollouts (``supervisor_check``).
        """
        seed, epoch = self.train_config.seed, self.schedule.epoch
        rng, controller = np.random.default_rng([seed, 12, epoch]), self.supervisor_controller()
        R = np.concatenate(
            [self.sample_supervisor(controller, rng, episode_seed(seed, 2, epoch * n + k)).R for k in range(n)]
        )
        gamma = self.config.gamma
        return float(monte_carlo_q_values(R, gamma, stationary_tail=gamma < 1.0)[:, 0].mean())

    def actor_range_set(self) -> bool:
        """Whether the bounded actor's range is set: by R_1's first samples, or loaded with the agent
        (:meth:`warm_start`)."""
        return len(self.r1) > 0 or self.init_from is not None

    def actor_controller(self) -> ActorController:
        """Line 4: p_prev <- u_theta, the actor's mean with the exploration noise the supervisor assumes for it."""
        return ActorController(policy_fn(self.agent, self.scaling), self.noise_cov)

    def supervisor_controller(self) -> Controller:
        """What a rollout of p executes (lines 6 and 11): p itself, or with ``supervisor_execution="actor-residual"``
        the actor plus p - p_hat."""
        if self.config.supervisor_execution == "actor-residual" and self.p_hat is not None:
            return ResidualActorController(
                policy_fn(self.agent, self.scaling), self.gps.policy, self.p_hat, self.noise_cov
            )
        return self.gps.policy

    def from_actor(self) -> bool:
        """Whether this sub-iteration samples the actor: line 4's start of each epoch (i = 1), unless
        ``supervisor_start="supervisor"`` goes on from the last epoch's final p (from epoch 1 on)."""
        s = self.schedule
        return s.iteration == 0 and (self.config.supervisor_start == "actor" or s.epoch == 0)

    def linearize_actor(self, S: Samples) -> LinearGaussianPolicy:
        """Line 8, p_hat <- linearize_policy(u_theta, S): the actor's mean actions on S fitted as a linear-Gaussian
        controller.

        Kept as :attr:`p_hat` (what the actor-residual execution subtracts).

        Args:
            S: the actor's samples of line 6.
        """
        with torch.no_grad():
            mean = self.agent.actor(
                torch.as_tensor(self.scaling.obs(S.obs[:, :-1].reshape(-1, S.obs.shape[2])), dtype=torch.float32)
            ).numpy()
        actions = np.clip(mean.astype(float), -1.0, 1.0).reshape(S.U.shape)
        self.p_hat = linearize_policy(S.X[:, :-1], actions, self.noise_cov)
        return self.p_hat

    def fit_dynamics(self, S: Samples) -> tuple[LinearGaussianDynamics, QuadraticCost] | None:
        """Line 7: the dynamics fitted to S (the GMM prior updated with it) and the cost expanded around it.

        None when the trajectory optimizer rejects S (:meth:`TrajectoryOptimizer.rejects`: samples
        of the last update's p that cost far more than those it came from stay out of the model; the actor's
        samples are never rejected).
        """
        if not self.from_actor() and self.gps.rejects(S):
            return None
        return self.gps.fit(S)

    def update_trajectory(
        self, S: Samples, p_hat: LinearGaussianPolicy | None, model: tuple[LinearGaussianDynamics, QuadraticCost] | None
    ) -> dict[str, Any]:
        """Line 9: p <- the KL-bounded update of eqs. (13)-(14) from p_hat (None: the last p), under the fitted
        ``model``.

        The trust region adapts only from samples of the controller the last update returned, not from the actor's
        (:meth:`from_actor`).
        """
        self.gps.control_limited, self.gps.action_bound = self.config.control_limited, self.supervisor_bound()
        entry = self.gps.update(S, reference=p_hat, adapt=not self.from_actor(), model=model)
        return {
            "trajopt_cost": entry.sample_cost,
            "trajopt_success": entry.success_rate,
            "eta": entry.eta,
            "kl": entry.kl,
            "kl_target": entry.kl_target,
            "step_mult": entry.step_mult,
        }

    def insert_supervision(self, S: Samples) -> dict[str, Any]:
        """Line 11: R_1 <- R_1 u (s_i, a_i, Q_i^to) of the final trajectory distribution p (Q^to from
        :meth:`TrajectoryOptimizer.q_targets`)."""
        c = self.config
        q, error = self.gps.q_targets(S, c.q_method, c.gamma)
        # Q^to at t = 0 beside the samples' own discounted return (the same stationary tail): how far the model's value
        # is from what ran
        mc = monte_carlo_q_values(S.R, c.gamma, stationary_tail=c.gamma < 1.0)
        row = {
            "trajopt_cost": float(-S.returns.mean()),
            "trajopt_success": float(S.success.mean()),
            "q_to": float(np.mean(q[:, 0])),
            "q_mc": float(mc[:, 0].mean()),
        }
        if c.supervisor_check:
            row["q_fresh"] = self.fresh_value(c.supervisor_check)
        if error is not None:
            # a failure of this epoch's supervision, not of the run: R_1 keeps its earlier targets
            message = f"epoch {self.schedule.epoch}: supervision skipped, R_1 not updated: {error}"
            log.warning("guided-DDPG %s", message)
            row["supervision_error"] = message
            return row
        obs, act = self.scaling.obs(S.obs[:, :-1].reshape(-1, S.obs.shape[2])), S.U.reshape(-1, S.U.shape[2])
        if (
            c.supervisor_action_bound > 0 and not self.actor_range_set()
        ):  # R_1's first samples set the actor's range (before its first update)
            self.agent.set_action_bound(
                np.minimum(c.action_bound, c.supervisor_action_bound * np.abs(act).max(axis=0)).clip(1e-6, None)
            )
            log.info(
                "guided-DDPG: the actor's range per joint, from R_1: %s",
                [round(float(b), 4) for b in self.agent.actor.bound],
            )
        self.r1.add(obs, act, q.reshape(-1))
        return row

    def actor_rollout(self, w_to: float) -> dict[str, Any]:
        """Lines 13-22: one exploration rollout of the actor, counted in :attr:`schedule`, and its row.

        An update of eqs. (15)-(16) (:meth:`update_agent`) follows every env step.

        Args:
            w_to: the supervision weight of this rollout (line 15; 0 once the supervisor is gone).
        """
        s = self.schedule
        row = self.explore(lambda: self.update_agent(w_to))
        row.update(w_to=w_to, phase=s.phase, epoch=s.epoch)
        s.n_roll, s.done_in_stage = s.n_roll + 1, s.done_in_stage + 1
        return row

    def warming_up(self) -> bool:
        # learning_starts counts the actor's own steps, not the supervisor's
        return self.env_steps - self.supervisor_steps < self.config.learning_starts

    def update_agent(self, w_to: float = 0.0) -> dict[str, torch.Tensor]:
        """Lines 18-21: N_to samples from R_1 (while ``w_to`` > 0), N_dd transitions from R_2, eqs. (15), (16) and (5).

        Args:
            w_to: the supervision weight of the rollout in progress (line 15).
        """
        c = self.config
        sup = self.r1.sample(c.supervision_batch) if len(self.r1) and w_to > 0 else None
        return self.agent.update(self.buffer.sample(c.batch_size), sup, w_to)

    # ----- checkpoints: this trainer's section, "guided" ---------------------------------
    def state_dict(self, interrupted: bool = False) -> dict[str, Any]:
        state = super().state_dict(interrupted)
        state["guided"] = {
            "r1": self.r1.state_dict(),
            "schedule": dataclasses.asdict(self.schedule),
            "gps": None if self.gps is None else self.gps.state_dict(),
            "gps_rng": self.gps_rng.bit_generator.state,
            "pending": self.pending,
            "supervisor_steps": self.supervisor_steps,
            "p_hat": self.p_hat,
        }
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        g = state["guided"]
        self.r1.load_state_dict(g["r1"])
        self.schedule = Schedule(**g["schedule"])
        if self.gps is not None:
            self.gps.load_state_dict(g["gps"])
        self.gps_rng.bit_generator.state = g["gps_rng"]
        self.pending = list(g["pending"])
        self.supervisor_steps = int(g["supervisor_steps"])
        self.p_hat = g.get(
            "p_hat"
        )  # None in checkpoints that predate it (they run supervisor_execution="linear", which needs none)
        self._rows = self.algorithm()  # Alg. 1 goes on from the loaded schedule


def _concat(samples: list[Samples]) -> Samples:
    return Samples(
        *(np.concatenate([getattr(s, k) for s in samples]) for k in ("X", "U", "obs", "R", "success")),
        [f for s in samples for f in s.finals],
    )


__all__ = ["GuidedDDPG", "GuidedTrainer", "Schedule"]
