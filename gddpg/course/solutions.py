"""Reference solutions of the notebook exercises (loaded only with GDDPG_SOLUTIONS=1, see :func:`gddpg.course.attempt`).

Try the exercise in its notebook before reading these. Equation numbers are
the paper's (Fan, Luo, Tomizuka, ICRA 2019). The guided losses of eqs.
(15)-(16) as pure functions of tensors live here until the package has them
as public functions of its own (they match :func:`gddpg.guided.critic_supervision_loss`
and :func:`gddpg.guided.actor_supervision_loss`).
"""

from __future__ import annotations

import math
import statistics
from typing import Any

import numpy as np
import torch

from gddpg.sim.cost import ACTION_WEIGHT
from gddpg.sim.env import SUCCESS_TOLERANCE


# ----- 00: the task ---------------------------------------------------------------
def seated(depth: float, lateral: float, geometry: Any) -> bool:
    """Seated: the leading face within 0.5 mm of full depth *and* inside the opening."""
    return bool(depth >= geometry.depth - SUCCESS_TOLERANCE and lateral < geometry.hole_half_width)


# ----- 01: DDPG, eqs. (2)-(5) -------------------------------------------------------
def critic_target(rew: torch.Tensor, done: torch.Tensor, next_q: torch.Tensor, gamma: float) -> torch.Tensor:
    """Eq. (2): y = r + gamma (1 - done) Q'(s', u'(s'))."""
    return rew + gamma * (1.0 - done) * next_q


def actor_loss(critic: Any, actor: Any, obs: torch.Tensor) -> torch.Tensor:
    """Eq. (3) as a loss to minimize: -(1/N) sum_j Q(s_j, u_theta(s_j)); its gradient is eq. (4)."""
    return -critic(obs, actor(obs)).mean()


def soft_update(target: list[torch.Tensor], source: list[torch.Tensor], tau: float) -> None:
    """Eq. (5), in place: target <- tau source + (1 - tau) target."""
    with torch.no_grad():
        for t, s in zip(target, source):
            t.mul_(1.0 - tau).add_(tau * s)


def ddpg_update(agent: Any, batch: Any) -> dict[str, torch.Tensor]:
    """One DDPG update of ``agent`` on ``batch`` (eqs. 2-5) from the three pieces above: critic, then actor, then
    targets."""
    c = agent.config
    with torch.no_grad():  # eq. (2): a fixed target from the target networks
        next_q = agent.critic_target(batch.next_obs, agent.actor_target(batch.next_obs))
        y = critic_target(batch.rew, batch.done, next_q, c.gamma)
    critic_loss = ((agent.critic(batch.obs, batch.act) - y) ** 2).mean()
    agent.critic_opt.zero_grad()
    critic_loss.backward()
    agent.critic_opt.step()

    loss = actor_loss(agent.critic, agent.actor, batch.obs)  # eqs. (3)-(4), through the critic just updated
    agent.actor_opt.zero_grad()
    loss.backward()
    agent.actor_opt.step()

    targets = [*agent.actor_target.parameters(), *agent.critic_target.parameters()]
    online = [*agent.actor.parameters(), *agent.critic.parameters()]
    soft_update(targets, online, c.tau)  # eq. (5)
    return {"critic_loss": critic_loss.detach(), "actor_loss": loss.detach(), "q_target": y.mean()}


# ----- 02: GPS trajectory optimization, eqs. (13)-(14) ------------------------------
def backward_step(C, c, F, f, V_next, v_next, dX):
    """One LQR backward step: returns (K, k, V, v)."""
    Q = C + F.T @ V_next @ F
    q = c + F.T @ (v_next + V_next @ f)
    Quu, Qux = Q[dX:, dX:], Q[dX:, :dX]
    K = -np.linalg.solve(Quu, Qux)
    k = -np.linalg.solve(Quu, q[dX:])
    V = Q[:dX, :dX] + Q[:dX, dX:] @ K
    v = q[:dX] + Q[:dX, dX:] @ k
    return K, k, 0.5 * (V + V.T), v


def step_kl(mu_x, Sigma_x, K, k, cov, K_hat, k_hat, cov_hat) -> float:
    """E_{x ~ N(mu_x, Sigma_x)} KL(N(K x + k, cov) || N(K_hat x + k_hat, cov_hat)): one step of eq. (13)'s KL."""
    P_hat = np.linalg.inv(cov_hat)
    dK, dk = K - K_hat, k - k_hat
    dm = dK @ mu_x + dk
    dU = len(k)
    logdet = np.linalg.slogdet(cov_hat)[1] - np.linalg.slogdet(cov)[1]
    return float(0.5 * (np.trace(P_hat @ cov) - dU + logdet + dm @ P_hat @ dm + np.trace(dK.T @ P_hat @ dK @ Sigma_x)))


def eta_step(eta: float, kl: float, kl_target: float, lo: float, hi: float) -> tuple[float, float, float]:
    """One bisection step of the dual (14) in log eta: returns (next eta, lo, hi).

    The KL falls as eta grows: KL above the target means eta is too small (raise the floor), below it too large.
    """
    if kl > kl_target:
        lo = eta
    else:
        hi = eta
    return math.sqrt(lo * hi), lo, hi


def assembly_cost(point_errors: np.ndarray, action: np.ndarray) -> float:
    """The paper's cost (Sec. IV-A): l(s, a) = 1e-4 ||a|| + sum_p ||FK_p(s) - p_tgt||, one norm per cost point."""
    d, a = np.asarray(point_errors, float), np.asarray(action, float)
    return float(ACTION_WEIGHT * np.linalg.norm(a) + np.linalg.norm(d, axis=1).sum())


def smooth_cost_grad(point_errors: np.ndarray, action: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Gradient of the smoothed cost sum_p sqrt(||d_p||^2 + alpha) + 1e-4 sqrt(||u||^2 + alpha): (l_d stacked to 3P,
    l_u)."""
    d, u = np.asarray(point_errors, float), np.asarray(action, float)
    l_d = d / np.sqrt((d * d).sum(axis=1, keepdims=True) + alpha)
    l_u = ACTION_WEIGHT * u / np.sqrt(u @ u + alpha)
    return l_d.ravel(), l_u


# ----- 03: guided-DDPG, eqs. (15)-(16) ----------------------------------------------
def w_to(c: float, n_roll: int) -> float:
    """w_to = c / (c + N_roll), N_roll the actor's rollouts so far."""
    return c / (c + n_roll)


def guided_epoch(trainer: Any):
    """One epoch of Alg. 1 (lines 4-23) from its six named steps, a generator of the epoch's rows (as
    GuidedTrainer.epoch)."""
    from gddpg.guided import supervision_weight

    c, s = trainer.config, trainer.schedule
    for i in range(c.n_trajopt):  # line 5
        p_prev = trainer.actor_controller() if i == 0 else trainer.supervisor_controller()  # line 4, then p_prev <- p
        S, row = yield from trainer.collect_samples(p_prev)  # line 6 (and line 10: into R_2)
        model = trainer.fit_dynamics(S)  # line 7
        p_hat = trainer.linearize_actor(S) if i == 0 else None  # line 8 (later: the last p)
        row.update(trainer.update_trajectory(S, p_hat, model))  # line 9
        s.next_iteration(c.n_trajopt)  # line 5: i + 1
        yield row
    S, row = yield from trainer.collect_samples(trainer.supervisor_controller())  # line 11: the final distribution
    row.update(trainer.insert_supervision(S))  # line 11: into R_1 with Q^to
    s.start_actor()  # line 12
    yield row
    for _ in range(s.n_ddpg):  # lines 12-22
        yield trainer.actor_rollout(supervision_weight(c.c, s.n_roll))
    s.next_epoch(c.n_inc, c.epochs)  # line 23


def action_bound(actions: np.ndarray, action_bound: float, k: float) -> np.ndarray:
    """The bounded actor's range per joint from R_1's first samples ``actions`` (N, dU): k max_i |a_ij|, capped at
    ``action_bound``."""
    largest = np.abs(np.asarray(actions, float)).max(
        axis=0
    )  # per joint, the magnitude (a joint may be pushed one way only)
    b = np.minimum(action_bound, k * largest)
    return b.clip(1e-6, None)  # no joint without range


def critic_loss_printed(q_dd, y, q_sup, q_to, w_to):
    """Eq. (15) as printed: (1/N_dd) sum (y - Q)^2 + w_to (1/N_to) sum (Q(s_i, a_i) - Q_i^to)^2."""
    return ((y - q_dd) ** 2).mean() + w_to * ((q_sup - q_to) ** 2).mean()


def critic_loss_lower_bound(q_dd, y, q_sup, q_to, w_to):
    """gddpg's default variant of eq. (15): the supervision term only where the critic is below Q^to."""
    return ((y - q_dd) ** 2).mean() + w_to * (torch.relu(q_to - q_sup) ** 2).mean()


def guided_actor_loss(q_pi, u_sup, a_sup, w_to):
    """Eq. (16), sign corrected, as a loss: -(1/N_dd) sum Q(s_j, u(s_j)) + w_to (1/N_to) sum ||u(s_i) - a_i||^2."""
    return -q_pi.mean() + w_to * ((u_sup - a_sup) ** 2).sum(dim=1).mean()


# ----- 04: ablations ----------------------------------------------------------------
def w_to_from_log(rows: list[dict], c: float) -> list[float]:
    """One w_to per actor rollout (phase "ddpg"), N_roll counting only the actor's earlier rollouts."""
    weights, n_roll = [], 0
    for row in rows:
        if row["phase"] == "ddpg":
            weights.append(c / (c + n_roll))
            n_roll += 1
    return weights


# ----- 05: Table I ------------------------------------------------------------------
def median_over_seeds(values: list, ran: list) -> tuple[float, bool]:
    """Median of rollouts-to-threshold, unreached seeds (None) at their ``ran``: (median, is only a lower bound)."""
    low = statistics.median([r if v is None else v for v, r in zip(values, ran)])
    high = statistics.median([math.inf if v is None else v for v in values])
    return low, low < high


# ----- 06: adaptability -------------------------------------------------------------
def offset_zero_row(agent: Any, scaling: Any, info: dict, episodes: int) -> tuple[float, float]:
    """The adaptability table's offset-0 row: (success rate, mean final depth in mm), seed 0, the checkpoint's
    options."""
    import gddpg
    from gddpg.rl.episodes import evaluate_policy

    env = gddpg.make_env(info["task"], **{**info["env_options"], "hole_offset": 0.0})
    finals: list[dict] = []
    _, success = evaluate_policy(agent, env, scaling, episodes, 0, final_infos=finals)
    return success, 1e3 * float(np.mean([f["insertion_depth"] for f in finals]))


# ----- 07: the sandbox --------------------------------------------------------------
def safe_success(finals: list[dict], limit: float) -> float:
    """The project's score: the fraction of episodes that end seated *and* never pushed at ``limit`` newtons or more
    (each episode's last info)."""
    if not finals:
        return 0.0
    return sum(bool(f["success"]) and float(f["peak_force"]) < limit for f in finals) / len(finals)
