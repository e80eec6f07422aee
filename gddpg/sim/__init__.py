"""The simulated task: the UR5 assembly scene (:mod:`~gddpg.sim.tasks`), the Gymnasium env (:mod:`~gddpg.sim.env`),
its controllers (:mod:`~gddpg.sim.control`), the paper's cost (:mod:`~gddpg.sim.cost`), and hand-written
controllers (:mod:`~gddpg.sim.scripted`, the spiral-search baseline :mod:`~gddpg.sim.spiral`).

The bottom layer: imports nothing of gddpg but :mod:`gddpg.validation`.
"""
