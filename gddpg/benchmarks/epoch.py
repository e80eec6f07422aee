"""``gddpg bench epoch``: one epoch's supervisor stage (Alg. 1 lines 4-11) from a checkpoint, by supervisor execution.

Loads a guided-DDPG checkpoint taken at the start of an epoch (``gddpg train
--algo guided-ddpg --rollouts R`` where R ends an epoch, e.g. 355 = the end of
epoch 4 at the defaults) and runs that epoch's supervisor stage again
``--repeats`` times per execution mode (``supervisor_execution``: "linear", p
itself as Alg. 1 prints it; "actor-residual", the actor plus p's change to the
linearized actor p_hat), each repeat with its own noise and start states and
the same ones for every mode; a mode may also be config overrides, as a sweep's
``--algos`` entry writes them after the algorithm (``control_limited=true``,
``supervisor_start=supervisor:q_method=monte_carlo``). Per repeat it prints the seated fraction and
sample cost of each sub-iteration and of the final samples (R_1's), whether
their Q^to was used or skipped, Q^to at t = 0 against the samples' own Monte
Carlo return, and the Monte Carlo return of ``--fresh`` new rollouts of the
final controller (the value Q^to estimates). The last line is the headline:
the median seated fraction of the final samples per mode.
"""

from __future__ import annotations

import argparse

import numpy as np

MODES = ("linear", "actor-residual")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "checkpoint", help="a guided-DDPG checkpoint.pt (or run directory) taken at the start of an epoch"
    )
    parser.add_argument("--repeats", type=int, default=5, help="repeats of the supervisor stage per mode (>= 1)")
    parser.add_argument(
        "--fresh", type=int, default=10, help="fresh rollouts of the final controller for its Monte Carlo value (>= 1)"
    )
    parser.add_argument(
        "--modes",
        default=",".join(MODES),
        help=f"comma-separated supervisor_execution values, or config overrides key=value:key=value "
        f"(default {','.join(MODES)})",
    )


def mode_overrides(mode: str) -> dict:
    """A ``--modes`` entry as guided-DDPG config overrides: a ``supervisor_execution`` value, or ``key=value:...``."""
    from gddpg.experiments.sweep import parse_entry

    if mode in MODES:
        return {"supervisor_execution": mode}
    if "=" not in mode:
        raise ValueError(
            f"--modes entry {mode!r}: a supervisor_execution value ({', '.join(MODES)}) or key=value overrides"
        )
    return parse_entry(f"guided-ddpg:{mode}")[1]


def stage(checkpoint: str, mode: str, repeat: int, fresh: int) -> dict:
    """Run the supervisor stage of the checkpoint's epoch once in ``mode`` (:func:`mode_overrides`); what it did."""
    import dataclasses
    import tempfile

    from gddpg.gps import sample_data
    from gddpg.gps.supervision import monte_carlo_q_values
    from gddpg.guided import GuidedDDPG, GuidedTrainer

    trainer = GuidedTrainer.from_checkpoint(
        checkpoint, GuidedDDPG, out_dir=tempfile.mkdtemp(prefix="gddpg-bench-epoch-")
    )  # the run's own directory stays untouched
    s = trainer.schedule
    if s.stage != "trajopt" or s.iteration != 0 or s.done_in_stage != 0:
        raise ValueError(
            f"{checkpoint} is not at the start of an epoch (stage {s.stage}, sub-iteration {s.iteration}, "
            f"{s.done_in_stage} rollouts in): use the checkpoint of a run that stopped at an epoch's end"
        )
    trainer.config = dataclasses.replace(trainer.config, **mode_overrides(mode))
    trainer.config.validate()
    trainer.gps_rng = np.random.default_rng([repeat, 101])  # this repeat's noise, the same for every mode
    trainer.rollout += 1000 * repeat  # and its start states (episode seeds follow the rollout count)
    final = {}
    insert = trainer.insert_supervision

    def keep_and_insert(S):
        final["S"] = S
        return insert(S)

    trainer.insert_supervision = keep_and_insert
    iterations = []
    for row in trainer.epoch():
        if row.get("trajopt_success") is not None:
            iterations.append((row["phase"], row["trajopt_success"], row["trajopt_cost"]))
        if row["phase"] == "final" and trainer.schedule.stage == "ddpg":
            break
    gamma = trainer.config.gamma
    F = sample_data(
        trainer.env,
        trainer.supervisor_controller(),
        fresh,
        np.random.default_rng([repeat, 202]),
        state_fn=trainer.state_fn,
        action_bound=trainer.agent.action_range(),
    )
    return {
        "iterations": iterations,
        "skipped": bool(row.get("supervision_error")),
        "q_to": row.get("q_to"),
        "q_mc": row.get("q_mc"),
        "fresh_mc": float(monte_carlo_q_values(F.R, gamma, stationary_tail=True)[:, 0].mean()),
        "fresh_seated": float(F.success.mean()),
        "final_seated": float(final["S"].success.mean()),
    }


def run(args: argparse.Namespace) -> int:
    if args.repeats < 1 or args.fresh < 1:
        raise ValueError(f"--repeats and --fresh must be integers >= 1; got {args.repeats} and {args.fresh}")
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    if not modes:
        raise ValueError(f"--modes must name at least one mode; got {args.modes!r}")
    for mode in modes:
        mode_overrides(mode)  # every entry checked before any runs
    seated: dict[str, list[float]] = {m: [] for m in modes}
    for repeat in range(args.repeats):
        for mode in modes:
            r = stage(args.checkpoint, mode, repeat, args.fresh)
            seated[mode].append(r["final_seated"])
            its = " | ".join(f"{p} {s:.1f} @ {c:.3g}" for p, s, c in r["iterations"])
            print(
                f"repeat {repeat} {mode:>14s}: {its} || Q^to {'skipped' if r['skipped'] else 'used'}: "
                f"Q^to(0) {r['q_to']:.3g}, own MC {r['q_mc']:.3g}, "
                f"fresh MC {r['fresh_mc']:.3g} (fresh seated {r['fresh_seated']:.1f})",
                flush=True,
            )
    print("final seated, median over repeats: " + ", ".join(f"{m} {np.median(v):.2f}" for m, v in seated.items()))
    return 0
