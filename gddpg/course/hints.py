"""The hint ladders of the notebook exercises: :func:`gddpg.course.hint` prints them one level at a time.

Level 1 says what the function must compute and why, level 2 how to build it
from the pieces at hand, level 3 gives the formula. The stub messages in the
notebooks stop short of level 1's detail, and :func:`gddpg.course.reveal`
prints the whole reference solution.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Hints:
    """One exercise's ladder.

    Args:
        number: the exercise's number in its notebook ("01.2": notebook 01, exercise 2).
        levels: the hints, vaguest first; the last one is the formula.
    """

    number: str
    levels: tuple[str, ...]


HINTS: dict[str, Hints] = {
    # ----- 00 -----
    "seated": Hints(
        "00.1",
        (
            "two conditions must both hold: deep enough, and inside the opening.",
            "compare depth with the hole's full depth less the env's tolerance (gddpg.sim.env.SUCCESS_TOLERANCE), and "
            "lateral with the opening's half-width.",
            "depth >= geometry.depth - SUCCESS_TOLERANCE and lateral < geometry.hole_half_width",
        ),
    ),
    # ----- 01 -----
    "critic_target": Hints(
        "01.1",
        (
            "the target is this step's reward plus the discounted value of the next state, with no future value after "
            "a terminal state.",
            "done is 1.0 on a terminal transition: multiply the bootstrapped part by something that is 0 there; the "
            "reward always counts.",
            "y = rew + gamma * (1 - done) * next_q",
        ),
    ),
    "actor_loss": Hints(
        "01.2",
        (
            "the actor wants its own action to score high under the critic; an optimizer minimizes, so flip the sign.",
            "evaluate the critic at (obs, actor(obs)) without detaching, average over the batch, and negate.",
            "loss = -critic(obs, actor(obs)).mean()",
        ),
    ),
    "soft_update": Hints(
        "01.3",
        (
            "each target tensor moves a small fraction tau of the way toward its source tensor, and must be changed "
            "where it is (the network holds it).",
            "loop over zip(target, source) under torch.no_grad() and use in-place tensor methods (mul_, add_, copy_).",
            "t.mul_(1 - tau).add_(tau * s) for each pair (t, s)",
        ),
    ),
    "ddpg_update": Hints(
        "01.4",
        (
            "one update is three steps in order: the critic regresses onto a fixed target, then the actor ascends the "
            "*updated* critic, then both target networks trail.",
            "the target uses agent.actor_target and agent.critic_target under torch.no_grad(); each loss gets "
            "zero_grad, backward and step of its own optimizer (agent.critic_opt, agent.actor_opt); the actor's "
            "backward must not leave gradients the next critic step would use.",
            "y = critic_target(b.rew, b.done, agent.critic_target(b.next_obs, agent.actor_target(b.next_obs)), gamma); "
            "critic loss mean((agent.critic(b.obs, b.act) - y)^2); "
            "actor loss -mean(agent.critic(b.obs, agent.actor(b.obs))); "
            "then soft_update(target params, online params, tau) for actor and critic",
        ),
    ),
    # ----- 02 -----
    "backward_step": Hints(
        "02.1",
        (
            "build the quadratic Q-function of this step from the cost and the next step's value, then minimize it "
            "over u.",
            "Q's Hessian adds the value's curvature seen through the dynamics; its linear term needs the value's "
            "gradient and the dynamics' offset f; the u-block gives the gains, the x-block the new value.",
            "Q = C + F^T V' F, q = c + F^T (v' + V' f), K = -Q_uu^-1 Q_ux, k = -Q_uu^-1 q_u, V = Q_xx + Q_xu K, "
            "v = q_x + Q_xu k",
        ),
    ),
    "step_kl": Hints(
        "02.2",
        (
            "it is the KL between two Gaussians over u, averaged over the state distribution: a covariance part, and a "
            "mean part that depends on x.",
            "the means differ by dK x + dk; averaging its squared P_hat-norm over x ~ N(mu_x, Sigma_x) gives the value "
            "at mu_x plus a trace term in Sigma_x.",
            "1/2 [tr(P_hat cov) - dU + log|cov_hat| - log|cov| + dm^T P_hat dm + tr(dK^T P_hat dK Sigma_x)], "
            "dm = dK mu_x + dk, P_hat = cov_hat^-1",
        ),
    ),
    "eta_step": Hints(
        "02.3",
        (
            "the KL falls as eta grows: decide which end of the bracket the current eta replaces, then pick the next "
            "eta inside the bracket.",
            "eta spans many decades, so bisect in log eta: the middle of [lo, hi] is their geometric mean.",
            "if kl > kl_target: lo = eta, else hi = eta; return sqrt(lo * hi), lo, hi",
        ),
    ),
    "assembly_cost": Hints(
        "02.4",
        (
            "the paper's cost is a small action penalty plus how far each cost point is from its target, summed over "
            "the points.",
            "take one Euclidean norm per point (a row of point_errors), not one over all of them and not squared; the "
            "action's norm is weighted by ACTION_WEIGHT.",
            "ACTION_WEIGHT * ||action|| + sum_p ||point_errors[p]||",
        ),
    ),
    "smooth_cost_grad": Hints(
        "02.5",
        (
            "the smoothed cost replaces each norm ||d|| by sqrt(||d||^2 + alpha); differentiate that, per point and "
            "for the action.",
            "the derivative of sqrt(||d||^2 + alpha) in d is d divided by the same square root: "
            "it stays finite at d = 0; the action term keeps its weight.",
            "l_d[p] = d_p / sqrt(||d_p||^2 + alpha) (stacked to 3P), l_u = ACTION_WEIGHT * u / sqrt(||u||^2 + alpha)",
        ),
    ),
    # ----- 03 -----
    "w_to": Hints(
        "03.1",
        (
            "the weight starts at exactly 1 on the actor's first rollout and fades as its rollouts accumulate, more "
            "slowly for a larger c.",
            "a ratio with c on top, and c plus the count of earlier actor rollouts below.",
            "w_to = c / (c + n_roll)",
        ),
    ),
    "guided_epoch": Hints(
        "03.2",
        (
            "an epoch is N_trajopt supervisor sub-iterations, one final sampling into R_1, then N_ddpg actor rollouts; "
            "every rollout's row is yielded once, and each loop's end moves trainer.schedule on (next_iteration, "
            "start_actor, next_epoch).",
            "sub-iteration i samples p_prev (the actor at i = 0, the supervisor's p, as "
            "trainer.supervisor_controller() executes it, later) with `yield from trainer.collect_samples(...)`, fits "
            "the model, linearizes the actor only at i = 0 (later None), updates the trajectory into the last row and "
            "calls schedule.next_iteration(c.n_trajopt); "
            "the final stage samples p, inserts it into R_1 and calls schedule.start_actor(); each actor rollout takes "
            "w_to = supervision_weight(c, trainer.schedule.n_roll); "
            "schedule.next_epoch(c.n_inc, c.epochs) ends the epoch.",
            "for i in range(c.n_trajopt): p_prev = trainer.actor_controller() if i == 0 else "
            "trainer.supervisor_controller(); S, row = yield from trainer.collect_samples(p_prev); "
            "model = trainer.fit_dynamics(S); p_hat = trainer.linearize_actor(S) if i == 0 else None; "
            "row.update(trainer.update_trajectory(S, p_hat, model)); "
            "s.next_iteration(c.n_trajopt); yield row | "
            "S, row = yield from trainer.collect_samples(trainer.supervisor_controller()); "
            "row.update(trainer.insert_supervision(S)); s.start_actor(); yield row | "
            "for _ in range(s.n_ddpg): yield trainer.actor_rollout(supervision_weight(c.c, s.n_roll)) | "
            "s.next_epoch(c.n_inc, c.epochs)",
        ),
    ),
    "action_bound": Hints(
        "03.3",
        (
            "each joint's range is set by how hard the supervisor's final samples pushed on that joint, scaled by k, "
            "never past the configured action_bound.",
            "per joint (axis 0 of the (N, 6) actions), the largest magnitude, not the largest signed value; cap it, "
            "and keep it above a tiny floor so no range is 0.",
            "b = clip(minimum(action_bound, k * max_i |a_ij|), 1e-6, None)",
        ),
    ),
    "critic_loss_printed": Hints(
        "03.4",
        (
            "DDPG's own regression onto y, plus a weighted regression of the critic onto the supervisor's values at "
            "the supervisor's samples.",
            "both terms are means of squares over their own batch; only the second is multiplied by w_to.",
            "mean((y - q_dd)^2) + w_to * mean((q_sup - q_to)^2)",
        ),
    ),
    "critic_loss_lower_bound": Hints(
        "03.5",
        (
            "as eq. (15), but the supervision term only counts where the critic is *below* the supervisor's value "
            "(Q^to bounds the optimal Q from below).",
            "a one-sided error: zero where q_sup >= q_to, squared shortfall where it is below; relu does that.",
            "mean((y - q_dd)^2) + w_to * mean(relu(q_to - q_sup)^2)",
        ),
    ),
    "guided_actor_loss": Hints(
        "03.6",
        (
            "DDPG's actor loss plus a weighted behaviour-cloning penalty that pulls the actor toward the supervisor's "
            "actions.",
            "the squared distance sums over the action's 6 dimensions, then averages over the samples; the penalty is "
            "added to the loss (the paper's printed + would push away).",
            "-mean(q_pi) + w_to * mean(sum_j (u_sup - a_sup)^2 over dim 1)",
        ),
    ),
    # ----- 04-06 -----
    "w_to_from_log": Hints(
        "04.1",
        (
            "one weight per actor row (phase 'ddpg'), in order; only actor rows advance the count.",
            "walk the rows keeping a counter of the actor rows seen so far; compute the weight before advancing it.",
            "for each row with phase 'ddpg': append c / (c + n), then n += 1",
        ),
    ),
    "median_over_seeds": Hints(
        "05.1",
        (
            "an unreached seed's true value lies beyond the rollouts it ran: count it there for a lower bound, and ask "
            "whether the median would change if it were infinite.",
            "compute the median twice, once with each None at its ran, once at math.inf; the first is the answer, and "
            "it is only a bound where the two differ.",
            "low = median([r if v is None else v]), high = median([inf if v is None else v]); return low, low < high",
        ),
    ),
    "offset_zero_row": Hints(
        "06.1",
        (
            "rebuild exactly the condition of that row (the checkpoint's task and env options, the hole where the "
            "policy believes it) and run the trainer's evaluation loop there.",
            "gddpg.make_env takes the task and options; evaluate_policy takes the agent, env, scaling, episode count, "
            "the table's seed and a list to fill with each episode's last info; average insertion_depth, then convert "
            "metres to mm.",
            "env = make_env(info['task'], **{**info['env_options'], 'hole_offset': 0.0}); _, success = "
            "evaluate_policy(agent, env, scaling, episodes, 0, final_infos=finals); "
            "return success, 1e3 * mean(f['insertion_depth'] for f in finals)",
        ),
    ),
    # ----- 07 -----
    "safe_success": Hints(
        "07.1",
        (
            "an episode passes the project only if it ends seated and its largest contact force stayed below the "
            "limit; score the fraction that pass.",
            "each item of finals is an episode's last info: read its 'success' and 'peak_force'; the protective stop "
            "trips at the limit, so equal is too much; divide by all episodes.",
            "sum(f['success'] and f['peak_force'] < limit for f in finals) / len(finals)",
        ),
    ),
}

__all__ = ["HINTS", "Hints"]
