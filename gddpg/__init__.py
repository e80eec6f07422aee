"""gddpg: guided-DDPG for high-precision assembly (Fan, Luo, Tomizuka, ICRA 2019)."""

from gddpg.env import AssemblyEnv, make_env
from gddpg.tasks import TASKS

__all__ = ["AssemblyEnv", "TASKS", "make_env"]
__version__ = "0.1.0"

import gymnasium as _gym

for _id, _task in (("gddpg/LegoInsertion-v0", "lego-2x2"), ("gddpg/UJoint-v0", "ujoint")):
    if _id not in _gym.registry:
        _gym.register(id=_id, entry_point="gddpg.env:AssemblyEnv", kwargs={"task": _task})
