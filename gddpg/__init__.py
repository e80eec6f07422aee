"""gddpg: guided-DDPG for high-precision assembly (Fan, Luo, Tomizuka, ICRA 2019).

The layers (README, "Layout"; the documentation's guide, "Layout of the package"): :mod:`gddpg.sim` the simulated task; the
learners :mod:`gddpg.rl`, :mod:`gddpg.gps` and :mod:`gddpg.guided`;
:mod:`gddpg.presets` the named settings; :mod:`gddpg.algorithms` the table of algorithms; :mod:`gddpg.experiments`;
:mod:`gddpg.commands` the command line.
"""

import importlib
import importlib.abc
import importlib.util
import sys

from gddpg.sim.env import AssemblyEnv, make_env
from gddpg.sim.tasks import TASKS

__all__ = ["AssemblyEnv", "TASKS", "make_env"]
__version__ = "0.1.0"

# Module paths of the flat package layout -> where the module is now. ``import gddpg.env`` and the
# like keep working: they give the moved module itself (one object, so monkeypatching either name patches both).
MOVED = {
    **{f"gddpg.{m}": f"gddpg.sim.{m}" for m in ("tasks", "env", "control", "cost", "scripted", "spiral")},
    **{f"gddpg.{m}": f"gddpg.experiments.{m}" for m in ("sweep", "analysis", "plots", "adapt")},
    "gddpg.evaluate_cli": "gddpg.commands.evaluate",
    "gddpg.train_cli": "gddpg.commands.train",
    "gddpg.plot_cli": "gddpg.commands.plot",
    "gddpg.replay_cli": "gddpg.commands.replay",
    "gddpg.demo": "gddpg.commands.demo",
    "gddpg.gps._checks": "gddpg.validation",
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds a module of :data:`MOVED` under its old name and returns the module at its new one."""

    def find_spec(self, fullname, path=None, target=None):
        return importlib.util.spec_from_loader(fullname, self) if fullname in MOVED else None

    def create_module(self, spec):
        module = importlib.import_module(MOVED[spec.name])
        spec.loader_state = module.__spec__
        return module

    def exec_module(self, module):
        module.__spec__ = module.__spec__.loader_state  # the import system set the old name's spec on it: put back its own


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.insert(0, _MovedModules())

import gymnasium as _gym  # noqa: E402

for _id, _task in (("gddpg/LegoInsertion-v0", "lego-2x2"), ("gddpg/UJoint-v0", "ujoint")):
    if _id not in _gym.registry:
        _gym.register(id=_id, entry_point="gddpg.sim.env:registered_env", kwargs={"task": _task})
