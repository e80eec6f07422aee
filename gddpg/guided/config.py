"""Guided-DDPG's hyperparameters (DDPG's plus Alg. 1's) and the supervision variants of Fig. 5."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from gddpg.gps.cost import SUPERVISOR_L2
from gddpg.gps.supervision import METHODS
from gddpg.guided.losses import CRITIC_TARGETS
from gddpg.rl.ddpg import DDPGConfig
from gddpg.sim.supervisor import STATE_FUNCTIONS
from gddpg.validation import check_choice, check_number

SUPERVISOR_EXECUTIONS = ("linear", "actor-residual")  # what the supervisor's rollouts of p execute (GuidedDDPGConfig)
SUPERVISOR_STARTS = ("actor", "supervisor")  # where each epoch's trajectory optimization starts (GuidedDDPGConfig)

# What a checkpoint that predates an option ran with: an option whose default is not its earlier behaviour
# must not change a resumed run (the bounded actor, then the normalized critic, were added later).
OPTIONS_BEFORE_THEY_EXISTED: dict[str, Any] = {"supervisor_action_bound": 0.0, "normalize_critic_action": False}


@dataclass
class GuidedDDPGConfig(DDPGConfig):
    """Guided-DDPG hyperparameters: DDPG's (batch N_dd = 64, |R_2| = 1e6, soft update 0.001) plus Alg. 1's.

    Paper, Sec. IV-A: EP = 100, N_ddpg = 21, N_trajopt = 3, N_inc = 15,
    |R_1| = 2000, N_to = N_dd = 64, c = 1. Options that go beyond the paper as
    printed say which value restores it; the measurements behind their
    defaults are on the documentation's results pages (``docs/results/``).

    Args:
        epochs: EP, epochs of Alg. 1 (after the last one the actor keeps exploring without supervisor).
        n_ddpg: N_ddpg, actor rollouts in the first epoch (line 12).
        n_inc: N_inc, added to N_ddpg after every epoch (line 23).
        n_trajopt: N_trajopt, trajectory-optimization sub-iterations per epoch (line 5).
        trajopt_samples: rollouts per ``sample_data`` call (not in the paper; GPS's usual 5).
        r1_size: |R_1|, capacity of the supervision buffer (transitions).
        supervision_batch: N_to, supervision samples per update (eqs. 15-16).
        c: decay constant of w_to = c / (c + N_roll) (Sec. III).
        critic_guidance: eq. (15)'s supervision term (False: Fig. 5's "w/o critic guidance").
        critic_target: how eq. (15) uses Q^to: "regression" (as printed,
            (Q - Q^to)^2) or "lower_bound" (max(0, Q^to - Q)^2). Q^to is the
            value of the supervisor's own policy, so it bounds the optimal Q
            that DDPG's critic estimates from below; see
            :func:`gddpg.guided.losses.critic_supervision_loss`.
        actor_guidance: eq. (16)'s supervision term (False: "w/o policy guidance").
        trajopt: run the semi-supervisor at all (False: pure DDPG on the same schedule).
        q_method: Q^to of eq. (15): "monte_carlo" (default: the final
            samples' own discounted return, the value of a controller that
            ran, which cannot diverge) or "quadratic" (the paper's: the
            quadratic Q of the model fitted to those samples; at full torques
            the final controller's closed loop under that model is unstable in
            most epochs and the value grows geometrically, so the epoch's
            supervision is skipped).
        trajopt_noise: std of the exploration noise added to the actor when the
            supervisor samples it, as a fraction of the actuator limits
            (:func:`gddpg.gps.trajopt.action_std`), whatever the env's
            ``torque_scale``: in torque mode 0.01 is 1.5 N m on the UR5's first
            three joints and 0.28 N m on the wrist (an action std of 1.0 at
            ``torque_scale=0.01``, 0.01 at 1.0); in cartesian mode a fraction of
            ``max_velocity``. It is the covariance that
            :func:`gddpg.gps.linearize_policy` needs for a deterministic actor
            (Alg. 1 line 8), and it sets how far the KL bound of eq. (13) lets
            each trajectory update move the mean.
        trajopt_l2: weight (1/m) of a quadratic point term in the supervisor's
            cost only (:class:`gddpg.gps.AssemblyCost` ``l2``; 0 is the paper's
            cost as printed). It shapes what the trajectory optimizer
            minimizes; Q^to is computed on the paper's cost, in the critic's
            reward scale.
        base_kl_step: the trust region's base KL step per time step (GPS reference: 0.2).
        noise_sigma: the actor's exploration noise (DDPG's OU σ, normalized
            action units, a fraction of the actuator limits). At full joint
            torques DDPG's 0.2 is a 30 N m std that throws the arm; a value
            equal to ``trajopt_noise`` makes the actor explore with the std the
            supervisor assumes when it linearizes it.
        supervisor_state: the supervisor's state, a key of
            :data:`gddpg.gps.trajopt.STATE_FUNCTIONS`: "point-velocities"
            (the wrench left out and the cost points' velocities added, as GPS
            does), "no-wrench", or "full" (the wrench kept, as the paper does;
            linear models of contact forces diverge over the horizon, see
            :func:`gddpg.gps.trajopt.state_without_wrench`).
        supervisor_action_bound: k; if > 0, when R_1 is first filled (Alg. 1
            line 11 of epoch 0, before the actor's first update) the actor's
            range per joint becomes b_j = k max_i |a_ij| over the supervisor's
            final samples, capped at ``action_bound``, and the actor is
            u = b ⊙ tanh(MLP(s)): the supervisor sets the scale of the actor's
            exploration, not only its centre. From then on the supervisor's own
            rollouts are clipped to ±b too (:func:`gddpg.gps.sample_data`'s
            ``action_bound``), since a linear-Gaussian controller has no range
            of its own. 0 is the paper as printed (the actor keeps
            ``action_bound``, the supervisor the whole range).
        normalize_critic_action: DDPG's option: the critic sees a / b, the
            action over the actor's range. With ``supervisor_action_bound=0``
            the range is 1 and a / 1 is exact, so it changes nothing there.

        supervisor_execution: what the supervisor's rollouts execute at
            sub-iterations i > 1 and in the final sampling (Alg. 1 lines 6
            and 11): "linear" (default; the paper's order: p itself, a
            linear-Gaussian controller fitted to the actor's five samples) or
            "actor-residual" (the actor plus p's change to the linearized
            actor p_hat, :class:`gddpg.gps.ResidualActorController`; a
            departure from Alg. 1 that keeps the actor's own feedback away
            from the samples the linear fit saw).
        actor_guidance_units: the units of eq. (16)'s ||u_theta(s_i) - a_i||^2:
            "env" (default: the env's normalized actions, as printed) or
            "range" (divided by the actor's range b per joint, so that a
            deviation of the whole range costs 1 whatever b is; with b of a
            few hundredths the "env" term is some 1e-3 of that).
        supervisor_start: where each epoch's trajectory optimization starts
            (Alg. 1 line 4): "actor" (default, the paper: p_prev <- u_theta,
            its samples linearized into p_hat, line 8) or "supervisor" (from
            epoch 1 on, p_prev <- the last epoch's final p, whose samples the
            KL bound then holds the update to: the supervisor's iterations
            accumulate across epochs as they do when it runs alone, and the
            actor is supervised by the controller the optimizer has been
            refining, no longer by a local improvement of itself). Epoch 0
            starts from the actor either way. "supervisor" runs p itself
            (``supervisor_execution="linear"``).
        control_limited: the trajectory update sees the range the
            supervisor's rollouts run in (the actor's, with
            ``supervisor_action_bound``): the mean command at the samples'
            mean states is kept inside it and a joint left on its bound gets
            no feedback (control-limited DDP, Tassa, Mansard and Todorov,
            ICRA 2014; :func:`gddpg.gps.box_qp`). False (default): the
            paper's unconstrained LQG, whose commands past the range are
            clipped where they run, unseen by the linear model.
        supervisor_check: rollouts of each epoch's final controller, beyond
            Alg. 1's, whose mean discounted return at t = 0 is logged as
            ``q_fresh`` beside ``q_to`` (the value eq. (15) uses) and ``q_mc``
            (its own samples' return): how far Q^to is from the value of
            the controller it describes. They go into no buffer and leave
            the run's own rollouts unchanged; 0 (default) runs none.
    A checkpoint written before an option existed resumes with that option's
    value of then (:data:`OPTIONS_BEFORE_THEY_EXISTED`), not today's default.
    """

    learning_starts: int = (
        0  # actor env steps of uniform random actions first; Alg. 1 has none (R_2 starts with the supervisor's samples)
    )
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
    q_method: str = "monte_carlo"
    trajopt_noise: float = 0.01
    trajopt_l2: float = SUPERVISOR_L2
    base_kl_step: float = 0.2
    supervisor_state: str = "point-velocities"
    supervisor_action_bound: float = 1.0
    normalize_critic_action: bool = True
    supervisor_execution: str = "linear"
    actor_guidance_units: str = "env"
    supervisor_start: str = "actor"
    supervisor_check: int = 0
    control_limited: bool = False

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GuidedDDPGConfig:
        """As :meth:`AgentConfig.from_dict`; a checkpoint's ``wrench_in_state`` (before ``supervisor_state``) is read
        as that, and an option it predates takes its value of then."""
        d = {**OPTIONS_BEFORE_THEY_EXISTED, **d}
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
        check_number("supervisor_action_bound", self.supervisor_action_bound, 0.0, 1e6)
        check_choice("critic_target", self.critic_target, CRITIC_TARGETS)
        check_choice("supervisor_state", self.supervisor_state, STATE_FUNCTIONS)
        check_choice("q_method", self.q_method, METHODS)
        check_choice("supervisor_execution", self.supervisor_execution, SUPERVISOR_EXECUTIONS)
        check_choice("actor_guidance_units", self.actor_guidance_units, ("env", "range"))
        check_choice("supervisor_start", self.supervisor_start, SUPERVISOR_STARTS)
        check_number("supervisor_check", self.supervisor_check, 0, 10000, integer=True)
        if self.supervisor_start == "supervisor" and self.supervisor_execution != "linear":
            raise ValueError(
                f"supervisor_start='supervisor' continues p itself and needs supervisor_execution='linear'; "
                f"got supervisor_execution={self.supervisor_execution!r}"
            )


# Fig. 5's supervision variants: config overrides of guided-DDPG.
VARIANTS: dict[str, dict[str, Any]] = {
    "guided-ddpg": {},
    "no-critic-guidance": {"critic_guidance": False},
    "no-actor-guidance": {"actor_guidance": False},
    "ddpg-supervision-in-replay": {"critic_guidance": False, "actor_guidance": False},
    "ddpg-schedule": {"trajopt": False},
    "critic-regression": {"critic_target": "regression"},  # eq. (15) exactly as printed
}


__all__ = ["VARIANTS", "GuidedDDPGConfig"]
