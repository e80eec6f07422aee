"""The one training loop of every agent: rollouts, replay, updates, evaluation, CSV log, checkpoints.

Per rollout (episode, as the paper counts them) the loop writes one row of
``OUT/progress.csv``; every ``eval_every`` rollouts it also runs a
deterministic evaluation (the policy's mean action, no noise) on the same
fixed set of episode seeds and fills ``eval_return`` / ``eval_success``. A
checkpoint (``OUT/checkpoint.pt``) holds everything that determines the rest
of the run: networks, targets, optimizers, noise, the replay buffer, the
random generators and the counters, so resuming from it continues exactly
as the uninterrupted run would (bitwise, on CPU with the same thread count).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import errno
import math
import os
import signal
import threading
import time
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

from gddpg import runlog
from gddpg.rl.base import Agent, get_algorithm
from gddpg.rl.buffer import ReplayBuffer
from gddpg.rl.config import AgentConfig, TrainConfig, with_env_bounds
from gddpg.rl.scaling import Scaling, policy_fn
from gddpg.rundir import hold
from gddpg.runlog import LOG_NAME, LogDamaged, RunLog, check_log
from gddpg.sim.env import make_task_env

CHECKPOINT_FORMAT = 1
# the last three: per-rollout safety statistics of envs that report them (the assembly env's info, see episode_stats)
BASE_COLUMNS = ("rollout", "env_steps", "updates", "return", "length", "success", "wall_time", "eval_return", "eval_success", "peak_force", "peak_speed", "protective_stop")


def episode_stats(info: dict[str, Any]) -> dict[str, Any]:
    """A rollout's peak tool force (N), peak TCP speed (m/s) and the protective-stop limit it crossed first (blank: none), from its last ``info``."""
    stop = info.get("protective_stop")
    return {"peak_force": info.get("peak_force"), "peak_speed": info.get("peak_speed"), "protective_stop": stop["limit"] if stop else None}


class NonFiniteError(RuntimeError):
    """Training produced a NaN or Inf; the last good checkpoint on disk was left untouched."""


class Interrupted(KeyboardInterrupt):
    """Training was stopped by SIGINT (Ctrl-C) or SIGTERM; ``signum`` says which, ``checkpoint`` where it was saved (or None)."""

    def __init__(self, signum: int = signal.SIGINT, checkpoint: Path | None = None, rollout: int = 0):
        super().__init__(signal.Signals(signum).name)
        self.signum, self.checkpoint, self.rollout = int(signum), checkpoint, rollout


class _JournaledBuffer(ReplayBuffer):
    """A replay buffer that can be put back as it was at the last :meth:`mark` (the rows it overwrote are kept until then)."""

    FIELDS = ("obs", "act", "rew", "next_obs", "done")

    def mark(self) -> None:
        self._journal: list[tuple[int, list[torch.Tensor]]] = []
        self._mark = (self.pos, self.size)

    def add(self, *args: Any, **kwargs: Any) -> None:
        if self.size == self.capacity and getattr(self, "_journal", None) is not None:
            self._journal.append((self.pos, [getattr(self, k)[self.pos].clone() for k in self.FIELDS]))
        super().add(*args, **kwargs)

    def rollback(self) -> None:
        for i, rows in reversed(self._journal):
            for k, v in zip(self.FIELDS, rows, strict=True):
                getattr(self, k)[i] = v
        self.pos, self.size = self._mark
        self.mark()


class _SignalGuard:
    """While training: SIGINT and SIGTERM raise :class:`Interrupted`, except inside :meth:`deferred` blocks, after which they do.

    A handler already set to ignore the signal (a sweep's worker ignores SIGINT) is left alone.
    """

    def __init__(self) -> None:
        self.depth, self.pending, self.previous = 0, None, {}

    def __enter__(self) -> _SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(sig) not in (signal.SIG_IGN, None):
                    self.previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, prev in self.previous.items():
            signal.signal(sig, prev)
        self.previous = {}

    def _handler(self, signum: int, frame: Any) -> None:
        if self.depth:
            self.pending = self.pending or signum
        else:
            raise Interrupted(signum)

    def deferred(self):
        guard = self

        class _Block:
            def __enter__(self):
                guard.depth += 1

            def __exit__(self, *exc: Any) -> None:
                guard.depth -= 1
                if not guard.depth and guard.pending and exc[0] is None:
                    signum, guard.pending = guard.pending, None
                    raise Interrupted(signum)

        return _Block()


def episode_seed(seed: int, stream: int, index: int) -> int:
    """Reset seed of episode ``index`` of ``stream`` (0: training, 1: evaluation) of a run seeded ``seed``."""
    return int(np.random.SeedSequence([seed, stream, index]).generate_state(1)[0])


def evaluate_policy(agent: Agent, env: gym.Env, scaling: Scaling, episodes: int, seed: int = 0, final_infos: list[dict] | None = None) -> tuple[float, float | None]:
    """Mean return and success rate of the deterministic policy over ``episodes`` seeded episodes.

    Args:
        agent: the agent (its ``act(obs, deterministic=True)`` is used).
        env: the env to run (reset with seeds ``episode_seed(seed, 1, i)``).
        scaling: the agent's observation/action scaling.
        episodes: number of episodes, >= 1.
        seed: the run's seed.
        final_infos: if given, each episode's last ``info`` is appended to it
            (e.g. the assembly env's ``insertion_depth``).

    Returns:
        (mean return, fraction of episodes whose last step reports
        ``info["success"]``, or None when the env does not report success).
    """
    returns, successes = [], []
    policy = policy_fn(agent, scaling)
    for i in range(episodes):
        obs, info = env.reset(seed=episode_seed(seed, 1, i))
        ret, done = 0.0, False
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            ret += float(r)
            done = term or trunc
        returns.append(ret)
        if final_infos is not None:
            final_infos.append(info)
        if "success" in info:
            successes.append(bool(info["success"]))
    return float(np.mean(returns)), (float(np.mean(successes)) if successes else None)


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return repr(v)
    return str(v)


# algorithm name -> the Trainer subclass its runs need (e.g. a supervisor's phases); unlisted algorithms use Trainer.
TRAINERS: dict[str, type[Trainer]] = {}


def register_trainer(name: str):
    """Class decorator: make a :class:`Trainer` subclass the loop of algorithm ``name`` (:func:`make_trainer`, :meth:`Trainer.from_checkpoint`)."""

    def deco(cls: type[Trainer]) -> type[Trainer]:
        TRAINERS[name] = cls
        return cls

    return deco


def trainer_class(algo: str) -> type[Trainer]:
    """The trainer class registered for ``algo`` (:func:`register_trainer`), else :class:`Trainer`."""
    get_algorithm(algo)  # ValueError naming the registered algorithms
    return TRAINERS.get(algo, Trainer)


def make_trainer(
    algo: str, task: str, config: AgentConfig | None = None, train: TrainConfig | None = None, env_options: dict[str, Any] | None = None, out_dir: str | os.PathLike | None = None
) -> Trainer:
    """The trainer ``algo`` runs with (:func:`trainer_class`); same arguments as :class:`Trainer`."""
    return trainer_class(algo)(algo, task, config, train, env_options, out_dir)


class Trainer:
    """Trains one agent on one task, logging to and checkpointing under ``out_dir``.

    A rollout counts as a success when the env's ``info["success"]`` is true
    at its last step (the part is seated when the rollout ends); envs that do
    not report success leave the success columns blank.

    Args:
        algo: registered algorithm name (``ddpg``, ``td3``, ``sac``, ...).
        task: a gddpg task name (e.g. ``lego-2x2``) or any Gymnasium id (e.g. ``Pendulum-v1``).
        config: the algorithm's config; None for its defaults.
        train: loop settings; None for :class:`TrainConfig` defaults.
        env_options: keyword arguments of ``gddpg.make_env(task, ...)`` (e.g. ``action_mode``).
        out_dir: where ``progress.csv`` and checkpoints go; None keeps nothing on disk.
    """

    def __init__(self, algo: str, task: str, config: AgentConfig | None = None, train: TrainConfig | None = None, env_options: dict[str, Any] | None = None, out_dir: str | os.PathLike | None = None):
        agent_cls = get_algorithm(algo)
        self.config = agent_cls.config_cls() if config is None else config
        if not isinstance(self.config, agent_cls.config_cls):
            raise ValueError(f"config must be a {agent_cls.config_cls.__name__} for algo {algo!r}; got {type(self.config).__name__}")
        self.config.validate()
        self.train_config = TrainConfig() if train is None else train
        self.train_config.validate()
        self.algo, self.task, self.env_options = algo, task, dict(env_options or {})
        self.env = make_task_env(task, self.env_options)
        self.eval_env = make_task_env(task, self.env_options)
        self.scaling = Scaling(self.env.observation_space, self.env.action_space)
        self.config = with_env_bounds(self.config, self.env)  # "env" defaults take the env's values (stored resolved in checkpoints)
        seed = self.train_config.seed
        if self.train_config.threads:
            torch.set_num_threads(self.train_config.threads)
        torch.manual_seed(seed)
        self.agent = agent_cls(self.scaling.obs_dim, self.scaling.act_dim, self.config, seed=seed)
        self.buffer = _JournaledBuffer(self.scaling.obs_dim, self.scaling.act_dim, self.config.buffer_size)
        self.rng = np.random.default_rng([seed, 7])  # uniform actions before learning starts
        self.rollout, self.env_steps, self.wall_time = 0, 0, 0.0
        self.best: tuple[float, float] | None = None  # (eval success, eval return) of best.pt
        self.init_from: str | None = None  # the checkpoint whose agent this run started from (:meth:`warm_start`)
        self.out_dir = None if out_dir is None else Path(out_dir)
        self.columns = list(BASE_COLUMNS) + list(agent_cls.loss_names)
        self.rows: list[dict[str, Any]] = []
        self.log = RunLog(None if self.out_dir is None else self.out_dir / LOG_NAME)  # a fresh run replaces an old progress.csv; a resumed one appends
        self.log_repaired: Path | None = None  # where a resume with repair_log kept the damaged log
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)

    # ----- one rollout ----------------------------------------------------------
    def run_rollout(self) -> dict[str, Any]:
        """Collect one training episode, updating the agent after every env step once learning has started."""
        c, env, agent, sc = self.config, self.env, self.agent, self.scaling
        obs, info = env.reset(seed=episode_seed(self.train_config.seed, 0, self.rollout))
        agent.reset()
        o = sc.obs(obs)
        ret, length, done = 0.0, 0, False
        sums: dict[str, torch.Tensor] = {}
        counts: dict[str, int] = {}
        while not done:
            if self.warming_up() and self.init_from is None:  # a loaded agent acts itself while the buffer fills
                a = self.rng.uniform(-1.0, 1.0, sc.act_dim) * agent.action_range()  # times 1.0 is exact: unbounded agents unchanged
            else:
                a = agent.act(o)
            next_obs, r, term, trunc, info = env.step(sc.action(a))
            if not (math.isfinite(r) and np.all(np.isfinite(next_obs))):
                raise NonFiniteError(f"the env returned a non-finite reward or observation at rollout {self.rollout + 1}, env step {self.env_steps + 1}; {self._last_good()}")
            o2 = sc.obs(next_obs)
            self.buffer.add(o, a, r, o2, term, trunc)
            self.env_steps += 1
            ret += float(r)
            length += 1
            done = term or trunc
            o = o2
            if not self.warming_up():
                for _ in range(c.updates_per_step):
                    for k, v in self.update_agent().items():
                        sums[k] = sums[k] + v if k in sums else v
                        counts[k] = counts.get(k, 0) + 1
        row: dict[str, Any] = {k: (sums[k] / counts[k]).item() for k in sums}
        bad = [k for k, v in row.items() if not math.isfinite(v)]
        if bad or not agent.all_finite():
            what = f"non-finite {', '.join(bad)}" if bad else "non-finite network parameters"
            raise NonFiniteError(f"{what} during rollout {self.rollout + 1} (update {agent.updates}); training stopped. {self._last_good()}")
        row.update(rollout=self.rollout + 1, env_steps=self.env_steps, updates=agent.updates, length=length, success=info.get("success") if "success" in info else None)
        row.update(episode_stats(info))
        row["return"] = ret
        return row

    def warming_up(self) -> bool:
        """Whether no update follows the next step (the first ``learning_starts`` env steps); its action is uniform random unless the agent was loaded (:meth:`warm_start`)."""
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
        """Deterministic evaluation (see :func:`evaluate_policy`) on this run's eval env and seeds."""
        return evaluate_policy(self.agent, self.eval_env, self.scaling, episodes or self.train_config.eval_episodes, self.train_config.seed)

    # ----- the loop -------------------------------------------------------------
    def train(self) -> list[dict[str, Any]]:
        """Run until ``train.rollouts`` rollouts (or ``max_env_steps``); returns this call's CSV rows.

        Raises :class:`NonFiniteError` on NaN/Inf (no checkpoint is written
        then). On SIGINT (Ctrl-C, KeyboardInterrupt) or SIGTERM, at any moment,
        the run is rolled back to the end of the last logged rollout
        (counters, replay buffer, random generators, networks and optimizers:
        the rollout or evaluation in progress is dropped), a checkpoint of that
        state is saved, and :class:`Interrupted` (a KeyboardInterrupt) is
        raised; resuming from it continues exactly as the uninterrupted run.
        A signal that arrives while a row is logged or a checkpoint written
        takes effect once that is done. While it runs it holds the lock on
        ``out_dir`` (:func:`gddpg.rundir.hold`): another process training
        there is refused (:class:`gddpg.rundir.RunDirBusy`, a ValueError).
        Every checkpoint records the log beside it
        (:meth:`gddpg.runlog.RunLog.record`), which :meth:`from_checkpoint` checks.
        """
        with hold(self.out_dir, "out_dir") if self.out_dir is not None else contextlib.nullcontext():  # one writer per run directory
            return self._train()

    def _train(self) -> list[dict[str, Any]]:
        tc = self.train_config
        start_rows = len(self.rows)
        bar = tqdm(total=tc.rollouts, initial=self.rollout, disable=not tc.progress, desc=f"{self.algo} {self.task}", unit="rollout")
        guard = _SignalGuard()
        with guard:
            try:
                with guard.deferred():
                    self._mark_boundary()
                while self.rollout < tc.rollouts and not (tc.max_env_steps and self.env_steps >= tc.max_env_steps):
                    t0 = time.perf_counter()
                    row = self.run_rollout()
                    self.rollout += 1
                    last = self.rollout >= tc.rollouts or bool(tc.max_env_steps and self.env_steps >= tc.max_env_steps)
                    if last or (tc.eval_every and self.rollout % tc.eval_every == 0):
                        row["eval_return"], row["eval_success"] = self.evaluate()
                        self._keep_best(row)
                    self.wall_time += time.perf_counter() - t0
                    row["wall_time"] = self.wall_time
                    with guard.deferred():  # the rollout boundary: logged, checkpointed, marked, or none of it
                        self._log(row)
                        if self.out_dir is not None and (last or (tc.checkpoint_every and self.rollout % tc.checkpoint_every == 0)):
                            self.save()
                        self._mark_boundary()
                    bar.set_postfix({"return": f"{row['return']:.3g}", **({"eval": f"{row['eval_return']:.3g}"} if "eval_return" in row else {})}, refresh=False)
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
        self.log.append(self.columns, [_fmt(row.get(k)) for k in self.columns])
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
            "counters": {"rollout": self.rollout, "env_steps": self.env_steps, "wall_time": self.wall_time, "best": self.best},
            "interrupted": interrupted,
            "init_from": self.init_from,
        }

    def save(self, path: str | os.PathLike | None = None, interrupted: bool = False) -> Path:
        """Write a checkpoint atomically (``OUT/checkpoint.pt`` by default; also a numbered copy if ``keep_checkpoints``)."""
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
    def from_checkpoint(cls, path: str | os.PathLike, train: TrainConfig | None = None, out_dir: str | os.PathLike | None = None, repair_log: bool = False) -> Trainer:
        """Rebuild a run from a checkpoint and continue it with :meth:`train`.

        Args:
            path: a checkpoint file, or a run directory holding ``checkpoint.pt``.
            train: loop settings for the continuation (for example a larger
                ``rollouts``); None keeps the checkpoint's. Its seed is ignored.
            out_dir: where to continue logging; None means the checkpoint's
                directory. ``progress.csv`` there must begin with the rows the
                checkpoint records (:func:`gddpg.runlog.check_log`: rows a
                kill left past the checkpoint are cut off, so none is
                duplicated); a log missing, truncated, edited or with a row
                twice is a :class:`~gddpg.runlog.LogDamaged` (a ValueError).
            repair_log: instead, keep a damaged log aside (``progress.csv.damaged``,
                :attr:`log_repaired`) and rewrite it from the checkpoint's copy of its rows.
        """
        state = load_checkpoint(path)
        if state.get("policy_only"):
            raise ValueError(f"checkpoint {str(path)!r} is a policy-only export (export_policy): it holds no replay buffer and cannot resume training")
        agent_cls = get_algorithm(state["algo"])
        tc = TrainConfig(**state["train_config"]) if train is None else dataclasses.replace(train, seed=state["train_config"]["seed"])
        file = _checkpoint_file(path)
        out = Path(out_dir) if out_dir is not None else file.parent
        registered = TRAINERS.get(state["algo"])
        if registered is not None and not issubclass(cls, registered):
            cls = registered
        with hold(out, "out_dir"):  # no other process may write the log while it is checked and cut
            same_dir = out.exists() and out.resolve() == file.parent.resolve()
            aside = None
            try:
                table = check_log(out / LOG_NAME, state.get("log"), int(state["counters"]["rollout"]), file, same_dir)
            except LogDamaged:
                if not repair_log:
                    raise
                table, aside = runlog.repair_log(out / LOG_NAME, state.get("log"), file)
            trainer = cls(state["algo"], state["task"], agent_cls.config_cls.from_dict(state["config"]), tc, state["env_options"], out)
            trainer.load_state_dict(state)
            trainer.log.load(table)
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

    def warm_start(self, path: str | os.PathLike, keep_replay: bool = False, *, state: dict[str, Any] | None = None) -> None:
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
            path: a checkpoint, ``best.pt`` or exported policy (:func:`export_policy`), or a run directory.
            keep_replay: also load the checkpoint's replay buffer (R_2 for
                guided-DDPG), so the new stage learns from the old stage's
                transitions beside its own (their rewards are the old env's).
                The checkpoint must hold one (an exported policy does not).
            state: the checkpoint at ``path`` if the caller has already read
                it with :func:`load_checkpoint` (``gddpg train --init-from``
                does, for its config), so that it is not read twice.
        """
        if self.rollout or self.agent.updates:
            raise ValueError(f"warm_start starts a fresh run from {str(path)!r}; this run has already taken {self.rollout} rollouts")
        if state is None:
            state = load_checkpoint(path)
        if state["algo"] != self.algo:
            raise ValueError(f"init_from: {str(path)!r} is a {state['algo']} run; this run's algo is {self.algo!r} (they must match)")
        if (state["obs_dim"], state["act_dim"]) != (self.scaling.obs_dim, self.scaling.act_dim):
            raise ValueError(
                f"init_from: {str(path)!r} has observation / action sizes {state['obs_dim']} / {state['act_dim']}, this run's task {self.task!r} {self.scaling.obs_dim} / {self.scaling.act_dim}"
            )
        try:
            self.agent.load_state_dict(state["agent"])
        except (RuntimeError, KeyError, ValueError) as e:
            reason = str(e).strip().splitlines()[0][:200] if str(e).strip() else type(e).__name__
            raise ValueError(f"init_from: the agent of {str(path)!r} does not fit this run's config (hidden_sizes and the algorithm's options must match the checkpoint's): {reason}") from e
        if keep_replay:
            if state.get("buffer") is None:
                raise ValueError(f"keep_replay: {str(path)!r} holds no replay buffer (an exported policy, or a light checkpoint); use a checkpoint.pt or best.pt that `gddpg train` wrote")
            self.buffer.load_state_dict(state["buffer"])
        self.init_from = str(path)


class _Sink:
    """A file for ``torch.save`` that remembers the OSError of a failed write (torch reports it as a RuntimeError without its errno)."""

    def __init__(self, f: Any):
        self.f, self.error = f, None

    def write(self, data: Any) -> int:
        try:
            return self.f.write(data)
        except OSError as e:
            self.error = e
            raise

    def flush(self) -> None:
        self.f.flush()


def write_error(e: OSError, path: Path) -> OSError:
    """An OSError naming ``path``, the cause and its errno name (``No space left on device (ENOSPC)``), and that the file there is kept."""
    cause = f"{os.strerror(e.errno)} ({errno.errorcode.get(e.errno, e.errno)})" if e.errno else str(e)
    kept = f"; the previous {path.name} there is kept" if path.exists() else ""
    return OSError(e.errno, f"cannot write {path}: {cause}{kept}")


def atomic_save(obj: Any, path: str | os.PathLike) -> Path:
    """``torch.save`` to a temporary file beside ``path``, then rename it over ``path``: a kill never leaves a partial file.

    A failed write (a full disk) is an OSError naming ``path`` and the cause (:func:`write_error`); the file at ``path`` is left as it was.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    sink = None
    try:
        with open(tmp, "wb") as f:
            sink = _Sink(f)
            torch.save(obj, sink)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        raise write_error(e, path) from e
    except RuntimeError as e:
        if sink is None or sink.error is None:
            raise
        raise write_error(sink.error, path) from e
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _checkpoint_file(path: str | os.PathLike) -> Path:
    p = Path(path)
    if p.is_dir():
        p = p / "checkpoint.pt"
    if not p.is_file():
        raise ValueError(f"checkpoint must be a checkpoint file or a run directory holding checkpoint.pt; got {str(path)!r}")
    return p


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read a checkpoint written by :meth:`Trainer.save` (a file or a run directory). Only load files you trust."""
    file = _checkpoint_file(path)
    if file.stat().st_size == 0:
        raise ValueError(f"checkpoint {str(file)!r} is empty (0 bytes): it is not a gddpg checkpoint; use a checkpoint.pt or best.pt that `gddpg train` wrote")
    try:
        if zipfile.is_zipfile(file):  # torch's format: every record carries a CRC32, which torch.load does not check
            with zipfile.ZipFile(file) as z:
                bad = z.testzip()
            if bad is not None:
                raise ValueError(f"record {bad} fails its CRC check")
        state = torch.load(file, map_location="cpu", weights_only=False)
    except Exception as e:  # truncated, text, flipped bytes: torch, pickle and zipfile raise anything
        reason = str(e).strip().splitlines()[0].split(". ")[0][:160] if str(e).strip() else "no message"
        raise ValueError(
            f"checkpoint {str(file)!r} cannot be read ({type(e).__name__}: {reason}): it is truncated, corrupted or not a checkpoint; use a checkpoint.pt or best.pt that `gddpg train` wrote"
        ) from e
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"checkpoint {str(file)!r} is not a gddpg checkpoint of format {CHECKPOINT_FORMAT}")
    missing = [k for k in ("algo", "task", "env_options", "config", "train_config", "obs_dim", "act_dim", "agent", "counters") if k not in state]
    if missing:
        raise ValueError(f"checkpoint {str(file)!r} lacks {', '.join(missing)}: it is damaged or not written by `gddpg train`")
    return state


# the sections of a checkpoint that load_agent reads; the rest (replay buffer, generators, a trainer's own) only resumes training
POLICY_SECTIONS = ("format", "algo", "task", "env_options", "config", "train_config", "obs_dim", "act_dim", "agent", "counters", "interrupted", "init_from")


def export_policy(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Write a copy of checkpoint ``src`` with only what :func:`load_agent` reads (:data:`POLICY_SECTIONS`; MBs instead of tens of MBs).

    The copy loads with :func:`load_agent` (``gddpg evaluate``, ``replay``,
    ``adapt``) but cannot resume training.

    Args:
        src: a checkpoint file or a run directory holding checkpoint.pt (e.g. ``RUN/best.pt``).
        dst: the file to write.
    """
    state = load_checkpoint(src)
    keep = {k: v for k, v in state.items() if k in POLICY_SECTIONS}
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    atomic_save({**keep, "policy_only": True}, dst)
    return dst


def load_agent(path: str | os.PathLike) -> tuple[Agent, Scaling, dict[str, Any]]:
    """The trained agent of a checkpoint, its scaling and the checkpoint's run description (no buffer)."""
    state = load_checkpoint(path)
    agent_cls = get_algorithm(state["algo"])
    env = make_task_env(state["task"], state["env_options"])
    scaling = Scaling(env.observation_space, env.action_space)
    env.close()
    agent = agent_cls(state["obs_dim"], state["act_dim"], agent_cls.config_cls.from_dict(state["config"]))
    agent.load_state_dict(state["agent"])
    info = {k: state[k] for k in ("algo", "task", "env_options", "config", "train_config", "counters")}
    return agent, scaling, info
