"""Exception hierarchy shared by every heeltoe package.

Every error that heeltoe raises on purpose derives from :class:`HeeltoeError`, so a
caller can catch one type. Messages name what was wrong and list what is allowed.
"""

from __future__ import annotations


class HeeltoeError(Exception):
    """Base class of all heeltoe errors."""


class ScenarioError(HeeltoeError, ValueError):
    """A scenario file is missing, malformed or holds a value that is not allowed.

    The message is one line: ``<file>: <field>: <what is wrong>; <what is allowed>``.
    """

    def __init__(self, path: str, field: str, problem: str) -> None:
        self.path = str(path)
        self.field = field
        self.problem = problem
        super().__init__(f"{self.path}: {field}: {problem}")


class PlannerError(HeeltoeError):
    """The pattern generator could not produce a plan (bad footsteps, no convergence)."""
