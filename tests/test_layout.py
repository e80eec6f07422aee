"""Issue 16's layout: the shared ring buffer, the guided update's public signature, one option grammar, the one table of
algorithms above rl/, the old module paths.
"""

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
