"""Checks of the notebook exercises: randomized inputs where every term matters, compared with the reference.

Each ``check_<name>(fn, ...)`` runs the learner's ``fn`` and raises
:class:`~gddpg.course.ExerciseNotDone` when it is still the stub, or
:class:`~gddpg.course.ExerciseWrong` naming the wrong term when its result
matches a known mistake (or, failing that, showing the largest difference as
got against expected, with the check's input there: :func:`got_vs_expected`).
On success it prints and returns a one-line summary. ``tests/test_course.py``
holds, per check, the wrong answers it must reject and the right one it accepts.

Every check is importable from here (``checks.check_critic_target(...)``); one module per notebook:

* :mod:`~gddpg.course.checks.compare`: what every check shares: :func:`got_vs_expected`, the mistake diagnosis.
* :mod:`~gddpg.course.checks.seating`: notebook 00 (the assembly env), :func:`check_seated`.
* :mod:`~gddpg.course.checks.ddpg`: notebook 01 (DDPG), the critic target, actor loss, soft update and update.
* :mod:`~gddpg.course.checks.trajopt`: notebook 02 (GPS and iLQG), the backward step, KL, eta step and costs.
* :mod:`~gddpg.course.checks.guided`: notebook 03 (guided-DDPG), w_to and one epoch of Alg. 1.
* :mod:`~gddpg.course.checks.supervision`: notebook 03, the action bound and the losses of eqs. (15)-(16).
* :mod:`~gddpg.course.checks.logs`: notebooks 04 (ablations) and 05 (algorithms), w_to from a log, medians over seeds.
* :mod:`~gddpg.course.checks.adaptability`: notebook 06 (adaptability), the offset-0 row.
* :mod:`~gddpg.course.checks.sandbox`: notebook 07 (the sandbox), success under a force limit.
"""

from gddpg.course.checks.adaptability import check_offset_zero_row
from gddpg.course.checks.compare import got_vs_expected
from gddpg.course.checks.ddpg import check_actor_loss, check_critic_target, check_ddpg_update, check_soft_update
from gddpg.course.checks.guided import check_guided_epoch, check_w_to, tiny_guided_trainer
from gddpg.course.checks.logs import check_median_over_seeds, check_w_to_from_log, synthetic_log
from gddpg.course.checks.sandbox import check_safe_success
from gddpg.course.checks.seating import check_seated
from gddpg.course.checks.supervision import (
    check_action_bound,
    check_critic_loss_lower_bound,
    check_critic_loss_printed,
    check_guided_actor_loss,
)
from gddpg.course.checks.trajopt import (
    check_assembly_cost,
    check_backward_step,
    check_eta_step,
    check_smooth_cost_grad,
    check_step_kl,
)

__all__ = [
    "check_action_bound",
    "check_actor_loss",
    "check_assembly_cost",
    "check_backward_step",
    "check_critic_loss_lower_bound",
    "check_critic_loss_printed",
    "check_critic_target",
    "check_ddpg_update",
    "check_eta_step",
    "check_guided_actor_loss",
    "check_guided_epoch",
    "check_median_over_seeds",
    "check_offset_zero_row",
    "check_safe_success",
    "check_seated",
    "check_smooth_cost_grad",
    "check_soft_update",
    "check_step_kl",
    "check_w_to",
    "check_w_to_from_log",
    "got_vs_expected",
    "synthetic_log",
    "tiny_guided_trainer",
]
