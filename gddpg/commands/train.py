"""``python -m gddpg train --algo ALGO --task TASK --seed S --rollouts N --out DIR``.

Every field of the config of every algorithm (:data:`gddpg.algorithms.ALGORITHMS`) is a flag (``--batch-size
64``, ``--hidden-sizes 400x300``, ``--reward-scale 10``, ...; values in the
grammar of :func:`gddpg.options.parse_field`, which also reads ``400,300``);
a flag the chosen algorithm does not have is an error. Env options go through
``--env KEY=VALUE`` (e.g. ``--env action_mode=cartesian --env horizon=100``).
``--preset NAME`` starts from a named setting of :mod:`gddpg.presets` (its env
options and config overrides, beneath ``--env`` and the flags); the run
records the name, and ``--resume`` keeps it.
Writes ``DIR/progress.csv`` (one row per rollout) and ``DIR/checkpoint.pt``;
``--resume`` continues a run in DIR from its checkpoint, exactly;
``--init-from CKPT`` starts a new run from another run's agent (a
curriculum's next stage: :meth:`gddpg.rl.trainer.Trainer.warm_start`).
Which of the two a run is, :func:`gddpg.algorithms.start_or_resume` decides
once the flags are checked against what DIR holds.

One process writes a run directory at a time: the command holds an OS lock
on DIR (:mod:`gddpg.rundir`) and a second one there exits 2 naming the
first's pid. The checkpoint records the log's rows; ``--resume`` refuses
(exit 2) a ``progress.csv`` that has lost, repeated or changed any of them,
and ``--resume --repair-log`` keeps such a file aside as
``progress.csv.damaged`` and rewrites it from the checkpoint's copy
(:mod:`gddpg.runlog`).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import signal
import sys
from pathlib import Path
from typing import Any, get_args

from gddpg.algorithms import ALGORITHMS, get_algorithm, start_or_resume
from gddpg.options import int_arg, out_arg, parse_env_options, parse_field, parse_value
from gddpg.presets import DEFAULT_PRESET, PRESETS, describe
from gddpg.rl.config import TrainConfig, field_types


def _converter(tp: Any):
    """An argparse ``type`` for a config field of type ``tp`` (:func:`gddpg.options.parse_field`)."""
    convert = functools.partial(parse_field, tp)
    args = get_args(tp)
    name = lambda t: (
        "tuple of integers (like 400x300)" if getattr(t, "__name__", "") == "tuple" else getattr(t, "__name__", "value")
    )
    if type(None) in args:  # an optional field: "float (or none)"
        inner = next(a for a in args if a is not type(None))
        convert.__name__ = f"{name(inner)} (or none)"
    else:
        convert.__name__ = name(tp)  # argparse names it in its error
    return convert


def config_fields() -> dict[str, tuple[Any, list[str]]]:
    """Union of the config fields of every algorithm: name → (type, algorithms having it)."""
    fields: dict[str, tuple[Any, list[str]]] = {}
    for name, cls in sorted(ALGORITHMS.items()):
        for f, tp in field_types(cls.config_cls).items():
            fields.setdefault(f, (tp, []))[1].append(name)
    return fields


def add_arguments(parser: argparse.ArgumentParser) -> None:
    algos = sorted(ALGORITHMS)
    parser.add_argument("--algo", required=True, choices=algos, help="algorithm")
    parser.add_argument(
        "--task", default="lego-2x2", help="gddpg task name or any Gymnasium id, e.g. Pendulum-v1 (default lego-2x2)"
    )
    parser.add_argument(
        "--out",
        required=True,
        type=out_arg,
        help="run directory: progress.csv and checkpoint.pt go here (one process at a time: a second one exits 2)",
    )
    parser.add_argument(
        "--env", action="append", metavar="KEY=VALUE", help="env option passed to gddpg.make_env (repeatable)"
    )
    parser.add_argument(
        "--preset",
        choices=list(PRESETS),
        default=None,
        help=(
            "named setting, its env options and config overrides beneath --env and the flags "
            f"(default {DEFAULT_PRESET}): {describe()}"
        ).replace("%", "%%"),
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its checkpoint.pt (its algo, task and config are used); its "
        "progress.csv must hold the rows the checkpoint records",
    )
    parser.add_argument(
        "--repair-log",
        action="store_true",
        help="with --resume: if progress.csv does not match the checkpoint (rows missing, repeated or changed, "
        "or the file deleted), keep it as progress.csv.damaged and rewrite it from the checkpoint's copy",
    )
    parser.add_argument(
        "--init-from",
        metavar="CKPT",
        help="start this new run from the agent (networks, optimizer moments) of a checkpoint, best.pt or "
        "exported policy of the same --algo: its config is the checkpoint's with the flags given here applied, "
        "its env what --task and --env say over its preset's env options; replay buffer and counters start empty",
    )
    parser.add_argument(
        "--keep-replay",
        action="store_true",
        help="with --init-from: also load its replay buffer, so the new run learns from the old run's "
        "transitions beside its own",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="delete the run already in --out (checkpoints, best.pt, progress.csv) and start anew; without it "
        "such an --out is an error",
    )
    g = parser.add_argument_group("training loop (TrainConfig)")
    for f in dataclasses.fields(TrainConfig):
        if f.name == "preset":  # its own flag above, with the choices
            continue
        flag = "--" + f.name.replace("_", "-")
        if f.type in ("bool", bool):
            g.add_argument(flag, action=argparse.BooleanOptionalAction, default=None, help=f"default {f.default}")
        else:
            g.add_argument(flag, type=int_arg, default=None, help=f"default {f.default}")
    g = parser.add_argument_group(
        "algorithm hyperparameters (default: the chosen algorithm's config; see gddpg.rl.*Config docstrings)"
    )
    for name, (tp, owners) in config_fields().items():
        flag = "--" + name.replace("_", "-")
        defaults = ", ".join(f"{a} {_show(getattr(ALGORITHMS[a].config_cls(), name))}" for a in owners)
        if tp is bool:
            g.add_argument(
                flag,
                dest=f"cfg_{name}",
                action=argparse.BooleanOptionalAction,
                default=None,
                help=f"default: {defaults}",
            )
        else:
            g.add_argument(
                flag,
                dest=f"cfg_{name}",
                metavar=name.upper(),
                type=_converter(tp),
                default=None,
                help=f"default: {defaults}",
            )


def _show(v: Any) -> str:
    return "x".join(map(str, v)) if isinstance(v, tuple) else str(v)


def build(args: argparse.Namespace):
    """The :class:`~gddpg.rl.trainer.Trainer` the arguments describe (ValueError on bad options):
    :func:`gddpg.algorithms.start_or_resume`'s."""
    tc_changes = {
        f.name: getattr(args, f.name)
        for f in dataclasses.fields(TrainConfig)
        if getattr(args, f.name, None) is not None
    }
    cfg_changes = {k[4:]: v for k, v in vars(args).items() if k.startswith("cfg_") and v is not None}
    if tc_changes.get("rollouts", 1) < 1:
        raise ValueError(
            f"--rollouts must be an integer >= 1 (the number of training episodes); got {tc_changes['rollouts']}"
        )
    overwrite = getattr(args, "overwrite", False)
    _check_out_path(args.out)
    if getattr(args, "repair_log", False) and not args.resume:
        raise ValueError("--repair-log rewrites the log of a run that --resume continues: give --resume too")
    init_from = getattr(args, "init_from", None)
    if getattr(args, "keep_replay", False) and not init_from:
        raise ValueError("--keep-replay loads the replay buffer of --init-from's checkpoint: give --init-from too")
    if args.resume:
        if init_from:
            raise ValueError(
                "--resume continues the run in --out from its own checkpoint; --init-from starts a new run "
                "from another's: give one of them"
            )
        if overwrite:
            raise ValueError("--resume continues the run in --out and --overwrite deletes it: give one of them")
        if not (Path(args.out) / "checkpoint.pt").is_file():
            raise ValueError(
                f"--resume: --out {args.out!r} holds no checkpoint.pt to continue from; start a run there "
                "without --resume"
            )
        if cfg_changes:
            raise ValueError(
                "--resume uses the checkpoint's config; drop "
                f"{', '.join('--' + k.replace('_', '-') for k in cfg_changes)}"
            )
    else:
        _check_fresh_out(Path(args.out), overwrite)
        foreign = sorted(set(cfg_changes) - {f.name for f in dataclasses.fields(get_algorithm(args.algo).config_cls)})
        if foreign:
            raise ValueError(f"algo {args.algo} has no option {', '.join('--' + k.replace('_', '-') for k in foreign)}")
    trainer = start_or_resume(
        args.algo,
        args.task,
        cfg_changes,
        tc_changes,
        parse_env_options(args.env),
        args.out,
        init_from=init_from,
        keep_replay=getattr(args, "keep_replay", False),
        repair_log=getattr(args, "repair_log", False),
    )
    if trainer.log_repaired is not None:
        print(
            f"gddpg train: {Path(args.out) / 'progress.csv'} did not match the checkpoint: kept as "
            f"{trainer.log_repaired}, and rewritten from the checkpoint's copy",
            file=sys.stderr,
        )
    if args.resume and trainer.finished():
        _nothing_to_train(trainer, "rollouts" in tc_changes)
    return trainer


def _nothing_to_train(trainer, rollouts_given: bool) -> None:
    """The ValueError of a ``--resume`` whose run has reached its ``--rollouts`` or ``--max-env-steps`` already."""
    tc, done = trainer.train_config, trainer.rollout
    limit = f"--rollouts {tc.rollouts}" + ("" if rollouts_given else " (the run's own)")
    if tc.max_env_steps and trainer.env_steps >= tc.max_env_steps:
        limit = f"--max-env-steps {tc.max_env_steps} (it has taken {trainer.env_steps})"
    raise ValueError(
        f"--resume: the run in {trainer.out_dir} already has {done} rollouts, which reaches {limit}: "
        f"nothing to train; give a larger --rollouts (e.g. --rollouts {done + tc.rollouts}) to continue it"
    )


RUN_FILES = ("checkpoint.pt", "best.pt", "progress.csv")


def _check_out_path(out: str) -> None:
    """ValueError unless ``out`` can be a run directory: not empty, not a file."""
    if not str(out).strip():
        raise ValueError("--out must name a directory; got an empty string (an unset shell variable?)")
    if Path(out).exists() and not Path(out).is_dir():
        raise ValueError(f"--out must be a directory (new, or holding a run to --resume); {out!r} is a file")


def _check_fresh_out(out: Path, overwrite: bool) -> None:
    """ValueError if ``out`` already holds a run (naming it and the ways on); with ``overwrite``, delete that run's
    files."""
    found = (
        sorted({*(f for f in RUN_FILES if (out / f).exists()), *(p.name for p in out.glob("checkpoint_*.pt"))})
        if out.is_dir()
        else []
    )
    if (out / "sweep.json").exists():
        raise ValueError(
            f"--out {str(out)!r} holds a sweep (sweep.json): its runs are in {out}/<entry>/seed<k>/; give "
            "one of those with --resume, or a new --out directory"
        )
    if not found:
        return
    if overwrite:
        for name in found:
            (out / name).unlink()
        return
    from gddpg.rl.checkpoint import load_checkpoint

    try:
        state = load_checkpoint(out / "checkpoint.pt")
        what = (
            f"a {state['algo']} run on {state['task']} at rollout {state['counters']['rollout']} of "
            f"{state['train_config']['rollouts']}"
        )
        resume = f"--algo {state['algo']} --resume"
    except ValueError:
        what, resume = f"a run ({', '.join(found)})", "--resume"
    raise ValueError(
        f"--out {str(out)!r} already holds {what}; continue it with {resume}, or give a new --out "
        "directory; --overwrite deletes it and starts anew"
    )


def run(args: argparse.Namespace) -> int:
    # a ValueError here is bad input: gddpg.cli prints it as one line and exits 2
    from gddpg.rundir import hold

    _check_out_path(args.out)
    out = Path(args.out)
    created = not out.exists()
    try:
        with hold(out, "--out"):  # before looking at what --out holds: a second process cannot slip in between
            return _train(build(args))
    finally:
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()  # bad input found after the lock was taken leaves no empty directory behind


def _train(trainer) -> int:
    """Train a built trainer; the exit status (0 done, 1 failed, 128 + signal interrupted)."""
    from gddpg.rl.interrupts import Interrupted
    from gddpg.rl.trainer import NonFiniteError

    try:
        rows = trainer.train()
    except Interrupted as e:
        name = signal.Signals(e.signum).name
        if e.checkpoint is None:
            print(f"\ngddpg train: interrupted by {name}; no checkpoint kept", file=sys.stderr)
        else:
            print(
                f"\ngddpg train: interrupted by {name}: checkpoint {e.checkpoint} saved after rollout "
                f"{e.rollout} (the rollout in progress was dropped);"
                f" continue with: gddpg train --algo {trainer.algo} --out {trainer.out_dir} --resume",
                file=sys.stderr,
            )
        return 128 + e.signum
    except NonFiniteError as e:
        print(f"gddpg train: error: {e}", file=sys.stderr)
        return 1
    except ValueError as e:  # raised by the run, not by its options: a failed run (exit 1), not bad input
        raise RuntimeError(f"training stopped: {e}") from e
    last = rows[-1] if rows else (trainer.rows[-1] if trainer.rows else None)
    if last is not None:
        ev = f", eval return {last['eval_return']:.4g}" if last.get("eval_return") is not None else ""
        sr = f", eval success {last['eval_success']:.2f}" if last.get("eval_success") is not None else ""
        print(
            f"{trainer.algo} on {trainer.task}: {trainer.rollout} rollouts, {trainer.env_steps} env "
            f"steps{ev}{sr}; log {trainer.out_dir / 'progress.csv'}"
        )
    return 0


__all__ = ["add_arguments", "build", "config_fields", "parse_env_options", "parse_value", "run"]
