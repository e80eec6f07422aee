"""The command line's front ends, one module per ``gddpg COMMAND`` (:mod:`gddpg.cli`).

Each provides ``add_arguments(parser)`` and ``run(args) -> int``: it parses, calls the library
(:mod:`gddpg.algorithms`, :mod:`gddpg.experiments`, ...) and prints. Nothing imports a command module but
:mod:`gddpg.cli`.

Imports of gddpg: any.
"""
