"""The versions of heeltoe and of what it runs on, as the logs record them and
``heeltoe --version`` prints them."""

from __future__ import annotations

import platform
import subprocess
from pathlib import Path

#: Distributions whose versions the ``versions`` record holds (the QP back ends included).
VERSIONED = (
    "heeltoe", "mujoco", "pin", "example-robot-data", "numpy", "scipy", "numba",
    "qpsolvers", "daqp", "osqp", "proxsuite", "clarabel", "mcap", "matplotlib",
    "foxglove-sdk", "mcap-protobuf-support",
)  # fmt: skip


def versions() -> dict[str, str]:
    """Python and package versions (from the installed distributions' metadata)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for dist in VERSIONED:
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out


def git_info() -> dict[str, str]:
    """The git commit of the heeltoe source in use and whether it has uncommitted changes
    (``{"commit": "unavailable"}`` for an installed wheel or without git)."""
    repo = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        if commit.returncode != 0:
            return {"commit": "unavailable"}
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        return {"commit": commit.stdout.strip(), "dirty": str(bool(dirty.stdout.strip())).lower()}
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unavailable"}
