"""The one training loop of every agent: rollouts, replay, updates, evaluation, CSV log, checkpoints.

Per rollout (episode, as the paper counts them) the loop writes one row of
``OUT/progress.csv``; every ``eval_every`` rollouts it also runs a
deterministic evaluation (the policy's mean action, no noise) on the same
fixed set of episode seeds and fills ``eval_return`` / ``eval_success``. A
checkpoint (``OUT/checkpoint.pt``) holds everything that determines the rest
of the run: networks, targets, optimizers, noise, the replay buffer, the
random generators and the counters, so resuming from it continues exactly
as the uninterrupted run would (bitwise, on CPU with the same thread count).

The trainer takes an agent class, not a name (names are
:mod:`gddpg.algorithms`'); the files are :mod:`gddpg.rl.checkpoint`'s, the
reaction to SIGINT and SIGTERM :mod:`gddpg.rl.interrupts`', and the episode
seeds and the evaluation :mod:`gddpg.rl.episodes`'.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from gddpg.rl.base import Agent
from gddpg.rl.checkpoint import CHECKPOINT_FORMAT, atomic_save, check_algorithm, checkpoint_file, load_checkpoint
from gddpg.rl.config import AgentConfig, TrainConfig, with_env_bounds
from gddpg.rl.episodes import episode_seed, episode_stats, evaluate_policy
from gddpg.rl.interrupts import Interrupted, JournaledBuffer, SignalGuard
from gddpg.rl.scaling import Scaling
from gddpg.rundir import hold
from gddpg.runlog import LOG_NAME, RunLog, format_value, resume_log
from gddpg.sim.env import make_task_env

# the last four: per-rollout safety statistics of envs that report them (the assembly env's info, see
# gddpg.rl.episodes.episode_stats)
BASE_COLUMNS = (
    "rollout",
    "env_steps",
    "updates",
    "return",
    "length",
    "success",
    "wall_time",
    "eval_return",
    "eval_success",
    "peak_force",
    "peak_speed",
    "protective_stop",
    "impact_speed",
)


class NonFiniteError(RuntimeError):
    """Training produced a NaN or Inf; the last good checkpoint on disk was left untouched."""


class Trainer:
    """Trains one agent on one task, logging to and checkpointing under ``out_dir``.

    A rollout counts as a success when the env's ``info["success"]`` is true
    at its last step (the part is seated when the rollout ends); envs that do
    not report success leave the success columns blank.

    Args:
        agent_cls: the agent to train (:class:`~gddpg.rl.ddpg.DDPG`, ...); its ``name`` is the run's ``algo``.
        task: a gddpg task name (e.g. ``lego-2x2``) or any Gymnasium id (e.g. ``Pendulum-v1``).
        config: the algorithm's config; None for its defaults.
        train: loop settings; None for :class:`TrainConfig` defaults.
        env_options: keyword arguments of ``gddpg.make_env(task, ...)`` (e.g. ``action_mode``).
        out_dir: where ``progress.csv`` and checkpoints go; None keeps nothing on disk.
    """

    def __init__(
        self,
        agent_cls: type[Agent],
        task: str,
        config: AgentConfig | None = None,
        train: TrainConfig | None = None,
        env_options: dict[str, Any] | None = None,
        out_dir: str | os.PathLike | None = None,
    ):
        algo = agent_cls.name
        self.config = agent_cls.config_cls() if config is None else config
        if not isinstance(self.config, agent_cls.config_cls):
            raise ValueError(
                f"config must be a {agent_cls.config_cls.__name__} for algo {algo!r}; got {type(self.config).__name__}"
            )
        self.config.validate()
        self.train_config = TrainConfig() if train is None else train
        self.train_config.validate()
        self.algo, self.task, self.env_options = algo, task, dict(env_options or {})
        self.env = make_task_env(task, self.env_options)
        self.eval_env = make_task_env(task, self.env_options)
        self.scaling = Scaling(self.env.observation_space, self.env.action_space)
        self.config = with_env_bounds(
            self.config, self.env
        )  # "env" defaults take the env's values (stored resolved in checkpoints)
        seed = self.train_config.seed
        if self.train_config.threads:
            torch.set_num_threads(self.train_config.threads)
        torch.manual_seed(seed)
        self.agent = agent_cls(self.scaling.obs_dim, self.scaling.act_dim, self.config, seed=seed)
        self.buffer = JournaledBuffer(self.scaling.obs_dim, self.scaling.act_dim, self.config.buffer_size)
        self.rng = np.random.default_rng([seed, 7])  # uniform actions before learning starts
        self.rollout, self.env_steps, self.wall_time = 0, 0, 0.0
        self.best: tuple[float, float] | None = None  # (eval success, eval return) of best.pt
        self.init_from: str | None = None  # the checkpoint whose agent this run started from (:meth:`warm_start`)
        self.out_dir = None if out_dir is None else Path(out_dir)
        self.columns = list(BASE_COLUMNS) + list(agent_cls.loss_names)
        self.rows: list[dict[str, Any]] = []
        self.log = RunLog(
            None if self.out_dir is None else self.out_dir / LOG_NAME
        )  # a fresh run replaces an old progress.csv; a resumed one appends
        self.log_repaired: Path | None = None  # where a resume with repair_log kept the damaged log
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)

    # ----- one rollout ----------------------------------------------------------
    def run_rollout(self) -> dict[str, Any]:
        """The next training rollout and its CSV row: one episode of the agent (:meth:`explore`)."""
        return self.explore(self.update_agent)

    def explore(self, update: Callable[[], dict[str, torch.Tensor]]) -> dict[str, Any]:
        """Collect one training episode, calling ``update`` (one gradient update) after every env step once learning
        has started.

        Args:
            update: one update of the agent, returning its losses (:meth:`update_agent`, or a subclass's with its own
                arguments).
        """
        c, env, agent, sc = self.config, self.env, self.agent, self.scaling
        obs, info = env.reset(seed=episode_seed(self.train_config.seed, 0, self.rollout))
        agent.reset()
        o = sc.obs(obs)
        ret, length, done = 0.0, 0, False
        sums: dict[str, torch.Tensor] = {}
        counts: dict[str, int] = {}
        while not done:
            if self.warming_up() and self.init_from is None:  # a loaded agent acts itself while the buffer fills
                a = (
                    self.rng.uniform(-1.0, 1.0, sc.act_dim) * agent.action_range()
                )  # times 1.0 is exact: unbounded agents unchanged
            else:
                a = agent.act(o)
            next_obs, r, term, trunc, info = env.step(sc.action(a))
            if not (math.isfinite(r) and np.all(np.isfinite(next_obs))):
                raise NonFiniteError(
                    f"the env returned a non-finite reward or observation at rollout {self.rollout + 1}, "
                    f"env step {self.env_steps + 1}; {self._last_good()}"
                )
            o2 = sc.obs(next_obs)
            self.buffer.add(o, a, r, o2, term, trunc)
            self.env_steps += 1
            ret += float(r)
            length += 1
            done = term or trunc
            o = o2
            if not self.warming_up():
                for _ in range(c.updates_per_step):
                    for k, v in update().items():
                        sums[k] = sums[k] + v if k in sums else v
                        counts[k] = counts.get(k, 0) + 1
        row: dict[str, Any] = {k: (sums[k] / counts[k]).item() for k in sums}
        bad = [k for k, v in row.items() if not math.isfinite(v)]
        if bad or not agent.all_finite():
            what = f"non-finite {', '.join(bad)}" if bad else "non-finite network parameters"
            raise NonFiniteError(
                f"{what} during rollout {self.rollout + 1} (update {agent.updates}); training stopped. "
                f"{self._last_good()}"
            )
        row.update(
            rollout=self.rollout + 1,
            env_steps=self.env_steps,
            updates=agent.updates,
            length=length,
            success=info.get("success") if "success" in info else None,
        )
        row.update(episode_stats(info))
        row["return"] = ret
        return row

    def warming_up(self) -> bool:
        """Whether no update follows the next step (the first ``learning_starts`` env steps); its action is uniform
        random unless the agent was loaded (:meth:`warm_start`)."""
        return self.env_steps < self.config.learning_starts

    def update_agent(self) -> dict[str, torch.Tensor]:
        """One gradient update on a minibatch from the replay buffer (subclasses add their own batches)."""
        return self.agent.update(self.buffer.sample(self.config.batch_size))

    def _last_good(self) -> str:
        if self.out_dir is None:
            return "no checkpoint is kept (out_dir is None)"
        path = self.out_dir / "checkpoint.pt"
        return f"the last good checkpoint is {path}" if path.exists() else "no checkpoint was saved yet"

    def evaluate(self, episodes: int | None = None) -> tuple[float, float | None]:
        """Deterministic evaluation (see :func:`~gddpg.rl.episodes.evaluate_policy`) on this run's eval env and
        seeds."""
        return evaluate_policy(
            self.agent, self.eval_env, self.scaling, episodes or self.train_config.eval_episodes, self.train_config.seed
        )

    # ----- the loop -------------------------------------------------------------
    def train(self) -> list[dict[str, Any]]:
        """Run until ``train.rollouts`` rollouts (or ``max_env_steps``); returns this call's CSV rows.

        Raises :class:`NonFiniteError` on NaN/Inf (no checkpoint is written
        then). On SIGINT (Ctrl-C, KeyboardInterrupt) or SIGTERM, at any moment,
        the run is rolled back to the end of the last logged rollout
        (counters, replay buffer, random generators, networks and optimizers:
        the rollout or evaluation in progress is dropped), a checkpoint of that
        state is saved, and :class:`~gddpg.rl.interrupts.Interrupted` (a KeyboardInterrupt) is
        raised; resuming from it continues exactly as the uninterrupted run.
        A signal that arrives while a row is logged or a checkpoint written
        takes effect once that is done. While it runs it holds the lock on
        ``out_dir`` (:func:`gddpg.rundir.hold`): another process training
        there is refused (:class:`gddpg.rundir.RunDirBusy`, a ValueError).
        Every checkpoint records the log beside it
        (:meth:`gddpg.runlog.RunLog.record`), which :meth:`from_checkpoint` checks.
        """
        with (
            hold(self.out_dir, "out_dir") if self.out_dir is not None else contextlib.nullcontext()
        ):  # one writer per run directory
            return self._train()

    def finished(self) -> bool:
        """Whether the run has taken ``train.rollouts`` rollouts or ``max_env_steps`` env steps: :meth:`train` has
        nothing left to do."""
        tc = self.train_config
        return self.rollout >= tc.rollouts or bool(tc.max_env_steps and self.env_steps >= tc.max_env_steps)

    def _train(self) -> list[dict[str, Any]]:
        tc = self.train_config
        start_rows = len(self.rows)
        bar = tqdm(
            total=tc.rollouts,
            initial=self.rollout,
            disable=not tc.progress,
            desc=f"{self.algo} {self.task}",
            unit="rollout",
        )
        guard = SignalGuard()
        with guard:
            try:
                with guard.deferred():
                    self._mark_boundary()
                while not self.finished():
                    t0 = time.perf_counter()
                    row = self.run_rollout()
                    self.rollout += 1
                    last = self.finished()
                    if last or (tc.eval_every and self.rollout % tc.eval_every == 0):
                        row["eval_return"], row["eval_success"] = self.evaluate()
                        self._keep_best(row)
                    self.wall_time += time.perf_counter() - t0
                    row["wall_time"] = self.wall_time
                    with guard.deferred():  # the rollout boundary: logged, checkpointed, marked, or none of it
                        self._log(row)
                        if self.out_dir is not None and (
                            last or (tc.checkpoint_every and self.rollout % tc.checkpoint_every == 0)
                        ):
                            self.save()
                        self._mark_boundary()
                    bar.set_postfix(
                        {
                            "return": f"{row['return']:.3g}",
                            **({"eval": f"{row['eval_return']:.3g}"} if "eval_return" in row else {}),
                        },
                        refresh=False,
                    )
                    bar.update(1)
            except KeyboardInterrupt as e:
                guard.depth += 1  # a second signal cannot cut the roll-back or the checkpoint short
                self._roll_back()
                path = None
                if self.out_dir is not None and self.agent.all_finite():
                    path = self.save(interrupted=True)
                raise Interrupted(getattr(e, "signum", signal.SIGINT), path, self.rollout) from None
            finally:
                bar.close()
        return self.rows[start_rows:]

    def _mark_boundary(self) -> None:
        """Remember the state at this rollout boundary (all but the replay buffer, which keeps a journal instead)."""
        self._light = True
        try:
            snap = copy.deepcopy(self.state_dict())
        finally:
            self._light = False
        self.buffer.mark()
        self._snapshot = (snap, len(self.rows), len(self.log.lines))

    def _roll_back(self) -> None:
        """Put the run back as it was at the last :meth:`_mark_boundary`."""
        snap, n_rows, n_lines = self._snapshot
        self.buffer.rollback()
        self.load_state_dict(snap)
        del self.rows[n_rows:]
        del self.log.lines[n_lines:]
        self._mark_boundary()

    def _keep_best(self, row: dict[str, Any]) -> None:
        """Save ``OUT/best.pt`` when this evaluation beats every earlier one (success rate first, then return).

        DDPG-style learners are unstable (an evaluation at 1.0 can be followed
        by one at 0.0), so the best evaluated policy is kept beside the latest.
        """
        score = (row["eval_success"] if row["eval_success"] is not None else -math.inf, row["eval_return"])
        if self.out_dir is not None and (self.best is None or score > self.best):
            self.best = score
            self.save(self.out_dir / "best.pt")

    def _log(self, row: dict[str, Any]) -> None:
        self.log.append(self.columns, [format_value(row.get(k)) for k in self.columns])
        self.rows.append(row)

    # ----- checkpoints ----------------------------------------------------------
    def state_dict(self, interrupted: bool = False) -> dict[str, Any]:
        return {
            "format": CHECKPOINT_FORMAT,
            "algo": self.algo,
            "task": self.task,
            "env_options": self.env_options,
            "config": self.config.to_dict(),
            "train_config": dataclasses.asdict(self.train_config),
            "obs_dim": self.scaling.obs_dim,
            "act_dim": self.scaling.act_dim,
            "agent": self.agent.state_dict(),
            "buffer": None if getattr(self, "_light", False) else self.buffer.state_dict(),
            "rng": {"torch": torch.get_rng_state(), "numpy": self.rng.bit_generator.state},
            "counters": {
                "rollout": self.rollout,
                "env_steps": self.env_steps,
                "wall_time": self.wall_time,
                "best": self.best,
            },
            "interrupted": interrupted,
            "init_from": self.init_from,
        }

    def save(self, path: str | os.PathLike | None = None, interrupted: bool = False) -> Path:
        """Write a checkpoint atomically (``OUT/checkpoint.pt`` by default; also a numbered copy if
        ``keep_checkpoints``)."""
        if path is None and self.out_dir is None:
            raise ValueError("out_dir is None: pass a path to save")
        path = Path(path) if path is not None else self.out_dir / "checkpoint.pt"
        state = self.state_dict(interrupted)
        if self.out_dir is not None and path.parent.resolve() == self.out_dir.resolve():
            state["log"] = self.log.record()  # the log beside it, as it stands: a resume checks it against this
        atomic_save(state, path)
        if self.train_config.keep_checkpoints and self.out_dir is not None and path == self.out_dir / "checkpoint.pt":
            atomic_save(state, self.out_dir / f"checkpoint_{self.rollout:06d}.pt")
        return path

    @classmethod
    def from_checkpoint(
        cls,
        path: str | os.PathLike,
        agent_cls: type[Agent],
        train: TrainConfig | None = None,
        out_dir: str | os.PathLike | None = None,
        repair_log: bool = False,
        *,
        state: dict[str, Any] | None = None,
    ) -> Trainer:
        """Rebuild a run from a checkpoint and continue it with :meth:`train` (:func:`gddpg.algorithms.resume` finds
        the classes by name).

        Args:
            path: a checkpoint file, or a run directory holding ``checkpoint.pt``.
            agent_cls: the run's agent class (a ValueError unless the checkpoint's ``algo`` is its name).
            train: loop settings for the continuation (for example a larger
                ``rollouts``); None keeps the checkpoint's. Its seed is ignored; its
                preset must be the checkpoint's (ValueError otherwise: the run's config came from it).
            out_dir: where to continue logging; None means the checkpoint's
                directory. ``progress.csv`` there must begin with the rows the
                checkpoint records (:func:`gddpg.runlog.check_log`: rows a
                kill left past the checkpoint are cut off, so none is
                duplicated); a log missing, truncated, edited or with a row
                twice is a :class:`~gddpg.runlog.LogDamaged` (a ValueError).
            repair_log: instead, keep a damaged log aside (``progress.csv.damaged``,
                :attr:`log_repaired`) and rewrite it from the checkpoint's copy of its rows.
            state: the checkpoint at ``path`` if the caller has already read it with :func:`load_checkpoint`.
        """
        if state is None:
            state = load_checkpoint(path)
        if state.get("policy_only"):
            raise ValueError(
                f"checkpoint {str(path)!r} is a policy-only export (export_policy): it holds no replay buffer and "
                "cannot resume training"
            )
        check_algorithm(state, agent_cls.name, path)
        tc = (
            TrainConfig(**state["train_config"])
            if train is None
            else dataclasses.replace(train, seed=state["train_config"]["seed"])
        )
        recorded = TrainConfig(**state["train_config"]).preset  # a checkpoint without one ran on the defaults
        if tc.preset != recorded:
            raise ValueError(
                f"checkpoint {str(path)!r} is a run of preset {recorded!r}: it cannot resume under preset {tc.preset!r}"
            )
        file = checkpoint_file(path)
        out = Path(out_dir) if out_dir is not None else file.parent
        with hold(out, "out_dir"):  # no other process may write the log while it is checked and cut
            same_dir = out.exists() and out.resolve() == file.parent.resolve()
            table, aside = resume_log(
                out / LOG_NAME, state.get("log"), int(state["counters"]["rollout"]), file, same_dir, repair_log
            )
            trainer = cls(
                agent_cls, state["task"], agent_cls.config_cls.from_dict(state["config"]), tc, state["env_options"], out
            )
            trainer.load_state_dict(state)
            trainer.log.load(table)
            if table is not None:  # a log begun by an older gddpg keeps its columns (it may lack later ones)
                trainer.columns = list(table[0])
            trainer.log_repaired = aside
        return trainer

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.agent.load_state_dict(state["agent"])
        if state["buffer"] is not None:  # None: a roll-back (the buffer rolls back by its journal)
            self.buffer.load_state_dict(state["buffer"])
        torch.set_rng_state(state["rng"]["torch"])
        self.rng.bit_generator.state = state["rng"]["numpy"]
        self.rollout = int(state["counters"]["rollout"])
        self.env_steps = int(state["counters"]["env_steps"])
        self.wall_time = float(state["counters"]["wall_time"])
        best = state["counters"].get("best")
        self.best = None if best is None else (float(best[0]), float(best[1]))
        self.init_from = state.get("init_from")

    def warm_start(
        self, path: str | os.PathLike, keep_replay: bool = False, *, state: dict[str, Any] | None = None
    ) -> None:
        """Start this fresh run from the agent of another run's checkpoint: a curriculum's next stage.

        The agent is loaded (its networks, target networks, optimizer
        moments, update count and noise state), and with ``keep_replay`` the
        replay buffer; the generators, counters and logs (and otherwise the
        buffer) stay this run's own, so this run's env options and
        config may differ from the checkpoint's (for example tighter
        clearances, or a force penalty). During the first ``learning_starts``
        env steps the loaded agent acts (with its exploration noise) instead
        of uniform random actions, and no update is made: the new buffer
        fills with its own behaviour first. Call it before :meth:`train`. The
        checkpoint is recorded in this run's checkpoints (``init_from``).

        Args:
            path: a checkpoint, ``best.pt`` or exported policy (:func:`~gddpg.rl.checkpoint.export_policy`), or a run
                directory.
            keep_replay: also load the checkpoint's replay buffer (R_2 for
                guided-DDPG), so the new stage learns from the old stage's
                transitions beside its own (their rewards are the old env's).
                The checkpoint must hold one (an exported policy does not).
            state: the checkpoint at ``path`` if the caller has already read
                it with :func:`load_checkpoint` (:func:`gddpg.algorithms.start_or_resume`
                does, for its config), so that it is not read twice.
        """
        if self.rollout or self.agent.updates:
            raise ValueError(
                f"warm_start starts a fresh run from {str(path)!r}; this run has already taken {self.rollout} rollouts"
            )
        if state is None:
            state = load_checkpoint(path)
        check_algorithm(state, self.algo, path)
        if (state["obs_dim"], state["act_dim"]) != (self.scaling.obs_dim, self.scaling.act_dim):
            raise ValueError(
                f"init_from: {str(path)!r} has observation / action sizes {state['obs_dim']} / {state['act_dim']}, "
                f"this run's task {self.task!r} {self.scaling.obs_dim} / {self.scaling.act_dim}"
            )
        try:
            self.agent.load_state_dict(state["agent"])
        except (RuntimeError, KeyError, ValueError) as e:
            reason = str(e).strip().splitlines()[0][:200] if str(e).strip() else type(e).__name__
            raise ValueError(
                f"init_from: the agent of {str(path)!r} does not fit this run's config "
                f"(hidden_sizes and the algorithm's options must match the checkpoint's): {reason}"
            ) from e
        if keep_replay:
            if state.get("buffer") is None:
                raise ValueError(
                    f"keep_replay: {str(path)!r} holds no replay buffer (an exported policy, or a light checkpoint); "
                    "use a checkpoint.pt or best.pt that `gddpg train` wrote"
                )
            self.buffer.load_state_dict(state["buffer"])
        self.init_from = str(path)
