"""The ``heeltoe`` console script (:func:`main`) and its sub-commands, one module each.

Each sub-command module defines ``register(subparsers)``, which adds its parser and sets
``func`` (a callable taking the parsed ``argparse.Namespace`` and returning an exit code).
The library functions the commands call live outside this package (:mod:`sim.run`,
:mod:`sim.log`, :mod:`sim.viewer`, :mod:`planner`).
"""

from sim.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
