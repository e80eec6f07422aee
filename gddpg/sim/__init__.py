"""The simulated task: the UR5 assembly scene (:mod:`~gddpg.sim.tasks`), the Gymnasium env (:mod:`~gddpg.sim.env`)
and its options (:mod:`~gddpg.sim.options`), its controllers (:mod:`~gddpg.sim.control`), the paper's cost
(:mod:`~gddpg.sim.cost`), the state layout (:mod:`~gddpg.sim.layout`), what the trajectory optimizer reads from
the env (:mod:`~gddpg.sim.supervisor`), and hand-written controllers (:mod:`~gddpg.sim.scripted`, the
spiral-search baseline :mod:`~gddpg.sim.spiral`).

The bottom layer of the package.

Imports of gddpg: validation.
Never imports: torch.
"""
