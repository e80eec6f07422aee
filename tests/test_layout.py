"""The package's layout: what each layer may import (declared in its docstring), the shared ring buffer, the guided
update's public signature, one option grammar, the one table of algorithms above rl/.
"""

import ast
import re
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import numpy as np
import pytest
import torch

from gddpg.options import parse_field
from gddpg.rl.buffer import RingBuffer


@pytest.mark.parametrize("n", [3, 7, 12])
def test_ring_buffer_add_rows_is_row_by_row(n):
    rng = np.random.default_rng(0)
    rows = rng.standard_normal((2, n, 2))
    batch, single = RingBuffer({"x": (2,)}, 5), RingBuffer({"x": (2,)}, 5)
    for chunk in rows:
        batch.add_rows(x=chunk)
        for r in chunk:
            single.add_rows(x=r[None])
    assert (batch.pos, batch.size) == (single.pos, single.size)
    assert torch.equal(batch.x, single.x)


def test_guided_update_without_supervision_is_ddpgs():
    from gddpg.guided import GuidedDDPG, GuidedDDPGConfig
    from gddpg.rl import DDPG, DDPGConfig
    from gddpg.rl.buffer import Batch

    g = torch.Generator().manual_seed(0)
    batch = Batch(
        torch.randn(8, 5, generator=g),
        torch.rand(8, 2, generator=g) * 2 - 1,
        -torch.rand(8, generator=g),
        torch.randn(8, 5, generator=g),
        torch.zeros(8),
    )
    torch.manual_seed(0)
    ddpg = DDPG(5, 2, DDPGConfig(hidden_sizes=(16,)))
    torch.manual_seed(0)
    guided = GuidedDDPG(5, 2, GuidedDDPGConfig(hidden_sizes=(16,)))
    a, b = ddpg.update(batch), guided.update(batch)  # no supervision batch: DDPG's update
    assert all(torch.equal(a[k], b[k]) for k in a) and set(a) == set(b)
    out = guided.update(batch, (batch.obs, batch.act, batch.rew), w_to=0.5)
    assert {"critic_supervision", "actor_supervision"} <= set(out)


def test_one_grammar_for_config_values():
    assert parse_field(tuple[int, ...], "64x64") == parse_field(tuple[int, ...], "64,64") == (64, 64)
    assert parse_field(int, "1e6") == 1_000_000 and parse_field(float, "1") == 1.0 and parse_field(bool, "0") is False
    assert parse_field(float | None, "none") is None and parse_field(str, "none") == "none"
    with pytest.raises(ValueError):
        parse_field(int, "many")


def test_one_table_of_algorithms_above_the_learners():
    import importlib
    import pkgutil

    import gddpg.rl
    from gddpg.algorithms import ALGORITHMS, resolve
    from gddpg.guided import GuidedDDPG, GuidedTrainer
    from gddpg.rl import DDPG, SAC, TD3, Agent, Trainer

    expected = {
        "ddpg": (DDPG, Trainer),
        "td3": (TD3, Trainer),
        "sac": (SAC, Trainer),
        "guided-ddpg": (GuidedDDPG, GuidedTrainer),
    }
    assert {n: (a.agent_cls, a.trainer_cls) for n, a in ALGORITHMS.items()} == expected
    assert all(a.name == n and a.config_cls is a.agent_cls.config_cls for n, a in ALGORITHMS.items())
    assert resolve("no-critic-guidance") == ("guided-ddpg", {"critic_guidance": False})

    # rl/ keeps no table of its own: no module holds a dict of agent or trainer classes
    def holds_classes(v):
        return isinstance(v, dict) and any(isinstance(c, type) and issubclass(c, (Agent, Trainer)) for c in v.values())

    modules = [importlib.import_module(f"gddpg.rl.{m.name}") for m in pkgutil.iter_modules(gddpg.rl.__path__)]
    assert [f"{mod.__name__}.{k}" for mod in modules for k, v in vars(mod).items() if holds_classes(v)] == []


PACKAGE = Path(__file__).resolve().parents[1] / "gddpg"
DECLARED = re.compile(r"^Imports of gddpg: (.+?)\.$", re.M)
NEVER = re.compile(r"^Never imports: (.+?)\.$", re.M)


def _units() -> dict[str, list[Path]]:
    """Each layer (a subpackage, a top-level module, or ``gddpg`` itself for its __init__) -> its files."""
    units = {"gddpg": [PACKAGE / "__init__.py"]}
    for path in sorted(PACKAGE.iterdir()):
        if path.is_dir() and (path / "__init__.py").exists():
            units[path.name] = sorted(path.rglob("*.py"))
        elif path.suffix == ".py" and path.name != "__init__.py":
            units[path.stem] = [path]
    return units


def _imports(path: Path) -> set[str]:
    """Every module name ``path`` imports, at the top or inside a function."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import (gddpg uses absolute imports only)"
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def _unit_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "gddpg":
        return None
    return (
        parts[1]
        if len(parts) > 1 and ((PACKAGE / parts[1]).is_dir() or (PACKAGE / f"{parts[1]}.py").exists())
        else "gddpg"
    )


def _declaration(files: list[Path]) -> tuple[set[str] | None, set[str]]:
    main = next(f for f in files if f.name == "__init__.py") if len(files) > 1 else files[0]
    doc = ast.get_docstring(ast.parse(main.read_text())) or ""
    found, never = DECLARED.search(doc), NEVER.search(doc)
    declared = None if found is None else {n.strip() for n in found.group(1).split(",")}
    return declared, set() if never is None else {n.strip() for n in never.group(1).split(",")}


def test_every_layer_imports_only_what_its_docstring_declares():
    units, graph = _units(), {}
    for unit, files in units.items():
        declared, never = _declaration(files)
        assert declared is not None, f"{unit}: its docstring has no line 'Imports of gddpg: ...'"
        assert declared <= set(units) | {"none", "any"}, (unit, declared - set(units))
        imports = set().union(*map(_imports, files))
        used = {_unit_of(m) for m in imports} - {None, unit}
        if declared != {"any"}:
            extra = used - declared
            assert not extra, f"{unit} imports {sorted(extra)} of gddpg, beyond what its docstring declares"
            graph[unit] = declared - {"none"}
        banned = {m for m in imports if m.split(".")[0] in never}
        assert not banned, f"{unit} imports {sorted(banned)}, which its docstring says it never imports"
    try:  # the declared layers stack: no import runs back up
        list(TopologicalSorter(graph).static_order())
    except CycleError as e:
        raise AssertionError(f"the declared imports form a cycle: {e.args[1]}") from None
    assert _declaration(units["gps"])[1] >= {"torch", "mujoco"}  # the trajectory optimizer is generic NumPy


def test_nothing_imports_a_command_but_the_cli():
    for unit, files in _units().items():
        if unit in ("commands", "cli"):
            continue
        for f in files:
            assert not any(m.startswith("gddpg.commands") for m in _imports(f)), f
