"""Experiments built on the algorithms: sweeps (:mod:`~gddpg.experiments.sweep`, which runs them with
:mod:`~gddpg.experiments.sweep_executors`, :mod:`~gddpg.experiments.sweep_manifest` and
:mod:`~gddpg.experiments.sweep_monitor`), their runs on disk (:mod:`~gddpg.experiments.runs`), their analysis
(:mod:`~gddpg.experiments.analysis`) and figures (:mod:`~gddpg.experiments.plots`), evaluation of a checkpoint
(:mod:`~gddpg.experiments.evaluation`) and the adaptability study (:mod:`~gddpg.experiments.adapt`).

Library code: the command line (:mod:`gddpg.commands`) and the notebooks call it.

Imports of gddpg: gddpg, algorithms, options, presets, rl, rundir, runlog, sim, validation.
"""
