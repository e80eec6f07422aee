"""Checks of notebook 03 (guided-DDPG), Alg. 1: the weight w_to and one guided epoch."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from gddpg.course import ExerciseWrong, unfinished
from gddpg.course.checks.compare import _call, _close, _diagnose, _done


def check_w_to(fn: Callable, seed: int = 0) -> str:
    """``fn(c, n_roll) -> float`` against :func:`gddpg.guided.supervision_weight` on random c and N_roll."""
    from gddpg.guided import supervision_weight

    rng = np.random.default_rng(seed)
    cs = [0.5, 1.0, 3.0, 10.0, 100.0, *rng.uniform(0.1, 200, 5)]
    ns = [0, 1, 2, 7, 100, 1000, *rng.integers(0, 5000, 5)]
    grid = [(float(c), int(n)) for c in cs for n in ns]
    got = [float(_call(fn, "w_to", c, n)) for c, n in grid]
    _diagnose(
        "w_to",
        got,
        [supervision_weight(c, n) for c, n in grid],
        [
            ("it is c / (1 + N_roll): the denominator is c + N_roll", [c / (1 + n) for c, n in grid]),
            (
                "it is 1 / (c + N_roll): the numerator is c, so that w_to = 1 at the first actor rollout",
                [1 / (c + n) for c, n in grid],
            ),
            (
                "it is off by one: the first actor rollout has N_roll = 0 and w_to = 1",
                [c / (c + n + 1) for c, n in grid],
            ),
        ],
        "differs from the reference weight",
        where=lambda i: f"c {grid[i][0]:.4g}, N_roll {grid[i][1]}",
    )
    return _done(f"w_to = c / (c + N_roll) on {len(grid)} (c, N_roll) pairs")


def tiny_guided_trainer(seed: int = 0, horizon: int = 20) -> Any:
    """A seeded guided-DDPG trainer small enough to run an epoch of Alg. 1 in seconds (the epoch check's, and notebook
    03's)."""
    from gddpg.algorithms import make_trainer
    from gddpg.guided import GuidedDDPGConfig
    from gddpg.rl import TrainConfig

    config = GuidedDDPGConfig(hidden_sizes=(32, 32), trajopt_samples=2, n_trajopt=2, n_ddpg=2, n_inc=1, epochs=2)
    return make_trainer(
        "guided-ddpg",
        "lego-2x2",
        config,
        TrainConfig(rollouts=50, eval_every=0, progress=False, seed=seed, checkpoint_every=0),
        {"horizon": horizon},
    )


_EPOCH_STEPS = (
    "actor_controller",
    "collect_samples",
    "fit_dynamics",
    "linearize_actor",
    "update_trajectory",
    "insert_supervision",
    "actor_rollout",
)


def _traced_epoch(trainer: Any, epoch: Callable, limit: int) -> tuple[list[tuple], list[dict]]:
    """Run ``epoch(trainer)`` with its steps recorded as (step, what it was given); stops after ``limit`` rows."""
    import itertools

    from gddpg.gps.policy import ActorController

    trace: list[tuple] = []

    def recorded(name: str, method: Callable) -> Callable:
        def call(*args: Any) -> Any:
            s = trainer.schedule
            if name == "collect_samples":
                arg = args[0]
                trace.append(
                    (
                        name,
                        "actor" if isinstance(arg, ActorController) else "p" if arg is trainer.gps.policy else "other",
                        s.stage,
                        s.iteration,
                    )
                )
            elif name == "update_trajectory":
                trace.append(
                    (
                        name,
                        "p_hat" if args[1] is not None else "None",
                        "model" if args[2] is not None else "no model",
                        s.iteration,
                    )
                )
            elif name == "actor_rollout":
                trace.append((name, round(float(args[0]), 12), s.n_roll))
            elif name in ("linearize_actor", "fit_dynamics", "insert_supervision"):
                trace.append((name, s.stage, s.iteration))
            return method(*args)

        return call

    for name in _EPOCH_STEPS:
        setattr(trainer, name, recorded(name, getattr(trainer, name)))
    out = epoch(trainer)
    rows = list(itertools.islice(out, limit)) if inspect.isgenerator(out) else list(out or [])[:limit]
    return trace, rows


_EPOCH_REFERENCE: dict[int, tuple] = {}


def check_guided_epoch(fn: Callable, seed: int = 0) -> str:
    """``fn(trainer)``, a generator of one epoch's rows from the trainer's six steps, against
    :meth:`GuidedTrainer.epoch` on a seeded tiny run."""
    if seed not in _EPOCH_REFERENCE:  # the library's epoch once per seed (a few seconds)
        t = tiny_guided_trainer(seed)
        trace, rows = _traced_epoch(t, lambda tr: type(tr).epoch(tr), 200)
        _EPOCH_REFERENCE[seed] = (
            trace,
            rows,
            [p.detach().clone() for p in t.agent.actor.parameters()],
            t.r1.q[: len(t.r1)].clone(),
            t.agent.actor.bound.clone(),
        )
    ref_trace, ref_rows, ref_actor, ref_q, ref_bound = _EPOCH_REFERENCE[seed]
    trainer = tiny_guided_trainer(seed)
    c = trainer.config
    try:
        trace, rows = _traced_epoch(trainer, fn, 3 * len(ref_rows))
    except NotImplementedError as e:
        raise unfinished("guided_epoch", str(e)) from None
    except (TypeError, AttributeError, ValueError, IndexError) as e:
        raise ExerciseWrong(f"guided_epoch: it raised {type(e).__name__}: {e}") from None
    for k, (mine, expected) in enumerate(zip(trace, ref_trace)):
        if mine == expected:
            continue
        step, want = expected[0], expected
        where = f"(step {k + 1} of the epoch, {want[0]})"
        if step == mine[0] == "collect_samples" and mine[1] == want[1]:
            raise ExerciseWrong(
                f"guided_epoch: the right call, but trainer.schedule stands at {mine[2:]}, expected {want[2:]} "
                f"(stage, sub-iteration) {where}: "
                "move it on at each loop's end (schedule.next_iteration(c.n_trajopt), schedule.start_actor())"
            )
        if mine[0] == "collect_samples" == step and want[1] == "actor":
            raise ExerciseWrong(
                "guided_epoch: the first sub-iteration samples the actor "
                f"(p_prev = trainer.actor_controller(), line 4), not {mine[1]!r} {where}"
            )
        if mine[0] == "collect_samples" == step and want[1] == "p":
            raise ExerciseWrong(
                "guided_epoch: after the first sub-iteration, and in the final stage, sample the supervisor's last p "
                f"(trainer.gps.policy), not the {mine[1]} {where}"
            )
        if (
            step == "linearize_actor"
            or mine[0] == "linearize_actor"
            or (mine[0] == step == "update_trajectory" and mine[1] != want[1])
        ):
            raise ExerciseWrong(
                "guided_epoch: linearize the actor only in the first sub-iteration (line 8); later p_hat is None, the "
                "trust region is around the last p"
            )
        if mine[0] == step == "update_trajectory":
            raise ExerciseWrong(
                "guided_epoch: pass update_trajectory the model that fit_dynamics returned for these samples (line 7)"
            )
        if step == "fit_dynamics":
            raise ExerciseWrong(
                "guided_epoch: fit the dynamics to each sub-iteration's samples (trainer.fit_dynamics(S), line 7) "
                f"before updating the trajectory {where}"
            )
        if step == "insert_supervision":
            raise ExerciseWrong(
                "guided_epoch: the final stage samples p and puts its samples into R_1 with their Q^to "
                "(trainer.insert_supervision(S), line 11)"
            )
        if mine[0] == step == "actor_rollout":
            raise ExerciseWrong(
                f"guided_epoch: actor rollout with N_roll {want[2]} took w_to {mine[1]:.4g}, expected {want[1]:.4g}: "
                "supervision_weight(c, trainer.schedule.n_roll)"
            )
        raise ExerciseWrong(
            f"guided_epoch: step {k + 1} of the epoch is {mine[0]}, expected {want[0]} (Alg. 1: {c.n_trajopt} "
            "sub-iterations, the final sampling, then the actor)"
        )
    if len(trace) != len(ref_trace):
        n_mine = sum(1 for t in trace if t[0] == "actor_rollout")
        n_ref = sum(1 for t in ref_trace if t[0] == "actor_rollout")
        if n_mine != n_ref:
            raise ExerciseWrong(
                f"guided_epoch: {n_mine} actor rollouts, expected N_ddpg = trainer.schedule.n_ddpg = {n_ref} (line 12)"
            )
        step = ref_trace[len(trace)][0] if len(trace) < len(ref_trace) else trace[len(ref_trace)][0]
        raise ExerciseWrong(
            f"guided_epoch: {len(trace)} steps, expected {len(ref_trace)} (first missing or extra: {step}; Alg. 1 has "
            f"{c.n_trajopt} sub-iterations)"
        )
    if len(rows) != len(ref_rows) or any("phase" not in r for r in rows):
        raise ExerciseWrong(
            f"guided_epoch: it yielded {len(rows)} rows, expected {len(ref_rows)}, each once: yield the row after each "
            "stage, and `yield from` collect_samples's rows"
        )
    returns, ref_returns = [r["return"] for r in rows], [r["return"] for r in ref_rows]
    _diagnose(
        "guided_epoch",
        returns,
        ref_returns,
        [],
        "its rollouts' returns differ from GuidedTrainer.epoch's",
        rtol=0,
        atol=0,
    )
    actor = [p.detach() for p in trainer.agent.actor.parameters()]
    if not (
        _close(actor, ref_actor, 0, 0)
        and torch.equal(trainer.r1.q[: len(trainer.r1)], ref_q)
        and torch.equal(trainer.agent.actor.bound, ref_bound)
    ):
        raise ExerciseWrong(
            "guided_epoch: same rollouts, but the actor or R_1 ends up differing from GuidedTrainer.epoch's"
        )
    phases = " ".join(r["phase"] for r in rows)
    return _done(f"{len(rows)} rollouts ({phases}) bit-identical to GuidedTrainer.epoch on a seeded tiny run")
