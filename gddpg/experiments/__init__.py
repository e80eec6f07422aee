"""Experiments built on the algorithms: sweeps (:mod:`~gddpg.experiments.sweep`), their analysis
(:mod:`~gddpg.experiments.analysis`) and figures (:mod:`~gddpg.experiments.plots`), evaluation of a checkpoint
(:mod:`~gddpg.experiments.evaluation`) and the adaptability study (:mod:`~gddpg.experiments.adapt`).

Library code: the command line (:mod:`gddpg.commands`) and the notebooks call it.
"""
