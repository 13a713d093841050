"""Sub-commands of the ``heeltoe`` console script, one module each.

Each module defines ``register(subparsers)`` which adds its parser and sets
``func`` (a callable taking the parsed ``argparse.Namespace`` and returning an exit code).
"""
