"""Command line: ``python -m gddpg COMMAND ...`` (also installed as ``gddpg``).

Each command lives in its own module, imported only when it runs (so
``bench env`` does not pay for importing torch). A command module provides
``add_arguments(parser)`` and ``run(args) -> int``.

The command modules are imported by name (:mod:`importlib`); nothing else imports one.

Imports of gddpg: options.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys

# command name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": (
        "gddpg.commands.demo",
        "train guided-DDPG on lego-2x2 for a few minutes: success rate, learning curve, meshcat replay",
    ),
    "bench": ("gddpg.benchmarks", "benchmarks that print figures (gddpg bench --help lists them)"),
    "train": (
        "gddpg.commands.train",
        "train an agent (ddpg, td3, sac, guided-ddpg) on a task or Gymnasium id, with CSV log and checkpoints",
    ),
    "replay": ("gddpg.commands.replay", "write the meshcat HTML replay of one evaluation episode of a checkpoint"),
    "evaluate": ("gddpg.commands.evaluate", "mean return and success rate of a checkpoint's deterministic policy"),
    "sweep": (
        "gddpg.commands.sweep",
        "train a grid of algorithms x seeds in parallel (or on Ray), resumable, with sweep.json and a summary",
    ),
    "plot": ("gddpg.commands.plot", "the paper's Fig. 5 / 6a-c learning curves and Table I from a sweep's runs"),
    "adapt": (
        "gddpg.commands.adapt",
        "adaptability study (paper Sec. IV-B.4): success under unknown hole offsets, other shapes, tighter clearances",
    ),
}


def main(argv: list[str] | None = None) -> int:
    """Run one command; exit status 0 done, 1 a run that failed, 2 bad input, 130/143 stopped by SIGINT/SIGTERM.

    No traceback is printed unless ``--debug`` is given (anywhere on the line).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    top = argparse.ArgumentParser(
        prog="gddpg",
        description="guided-DDPG for high-precision assembly (add --debug to any command to see tracebacks)",
    )
    top.add_argument(
        "command",
        choices=sorted(COMMANDS),
        help="; ".join(f"{k}: {v[1]}" for k, v in sorted(COMMANDS.items())).replace("%", "%%"),
    )
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        top.parse_args(argv[:1] or ["--help"])  # prints help or the error naming the choices
        return 2
    name = argv[0]
    module = importlib.import_module(COMMANDS[name][0])
    parser = argparse.ArgumentParser(prog=f"gddpg {name}", description=COMMANDS[name][1])
    parser.add_argument("--debug", action="store_true", help="print the traceback of an error instead of one line")
    module.add_arguments(parser)
    from gddpg.options import attach_values

    args = parser.parse_args(attach_values(parser, argv[1:]))
    try:
        return int(module.run(args) or 0)
    except ValueError as e:  # bad input found past argparse: the message names the option, no traceback
        if debug:
            raise
        print(f"gddpg {name}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        if debug:
            raise
        signum = getattr(e, "signum", signal.SIGINT)
        print(f"gddpg {name}: interrupted by {signal.Signals(signum).name}", file=sys.stderr)
        return 128 + signum
    except OSError as e:  # a failed write or read (a full disk): the message names the path and the cause
        if debug:
            raise
        where = f": {e.filename}" if e.filename and str(e.filename) not in str(e.strerror) else ""
        print(f"gddpg {name}: error: {e.strerror or e}{where}", file=sys.stderr)
        return 1
    except Exception as e:  # a run that failed: one line naming what failed; --debug shows where
        if debug:
            raise
        print(f"gddpg {name}: error: {type(e).__name__}: {e} (add --debug for the traceback)", file=sys.stderr)
        return 1
