"""gddpg: guided-DDPG for high-precision assembly (Fan, Luo, Tomizuka, ICRA 2019).

The layers (README, "Layout"; the documentation's guide, "Layout of the package"): :mod:`gddpg.sim` the simulated task;
the learners :mod:`gddpg.rl`, :mod:`gddpg.gps` and :mod:`gddpg.guided`;
:mod:`gddpg.presets` the named settings; :mod:`gddpg.algorithms` the table of algorithms; :mod:`gddpg.experiments`;
:mod:`gddpg.commands` the command line.

Imports of gddpg: sim.
"""

import gymnasium as _gym

from gddpg.sim.env import AssemblyEnv, make_env
from gddpg.sim.tasks import TASKS

__all__ = ["AssemblyEnv", "TASKS", "make_env"]
__version__ = "0.1.0"

for _id, _task in (("gddpg/LegoInsertion-v0", "lego-2x2"), ("gddpg/UJoint-v0", "ujoint")):
    if _id not in _gym.registry:
        _gym.register(id=_id, entry_point="gddpg.sim.env:registered_env", kwargs={"task": _task})
