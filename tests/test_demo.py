"""The demo's training stops at consistent success: CONSISTENT evaluations in a row at >= 0.9, or the budget."""

from dataclasses import dataclass

import pytest

from gddpg.commands.demo import CONSISTENT, EVAL_EVERY, train_until_consistent
from gddpg.rl.config import TrainConfig


@dataclass
class ScriptedTrainer:
    """A trainer whose evaluation after each period of EVAL_EVERY rollouts reads the next value of ``evals``."""

    evals: list

    def __post_init__(self):
        self.rollout, self.train_config, self.calls = 0, TrainConfig(progress=False), []

    def train(self):
        start, self.rollout = self.rollout, self.train_config.rollouts
        self.calls.append(self.rollout)
        rows = [{"rollout": r + 1} for r in range(start, self.rollout)]
        rows[-1]["eval_success"] = self.evals[len(self.calls) - 1]
        return rows


@pytest.mark.parametrize(
    ("evals", "until", "stops_at"),
    [
        ([0.0, 0.9, 0.3, 1.0, 0.9, 0.0, 1.0], True, 5 * EVAL_EVERY),  # a lone 0.9 does not count; two in a row stop it
        ([0.0, 0.9, 0.3, 1.0, 0.9, 0.0, 1.0], False, 7 * EVAL_EVERY),  # off: the whole budget
        ([0.0, 0.8, 0.89, 0.9, 0.2, 0.0, 0.95], True, 7 * EVAL_EVERY),  # never twice in a row: the whole budget
    ],
)
def test_training_stops_after_consistent_evaluations(evals, until, stops_at):
    assert CONSISTENT == 2
    trainer = ScriptedTrainer(evals)
    train_until_consistent(trainer, 7 * EVAL_EVERY, until)
    assert trainer.rollout == stops_at and trainer.calls == list(range(EVAL_EVERY, stops_at + 1, EVAL_EVERY))


def test_a_budget_that_is_not_a_multiple_of_the_evaluation_period_ends_on_the_budget():
    trainer = ScriptedTrainer([0.0, 0.0, 1.0])
    train_until_consistent(trainer, 2 * EVAL_EVERY + 5, True)
    assert trainer.calls == [EVAL_EVERY, 2 * EVAL_EVERY, 2 * EVAL_EVERY + 5]
