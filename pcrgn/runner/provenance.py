"""Where and with what software a run was made, for its results file's `provenance`.

The package version, the git commit of the checkout the package runs from (where it is one,
and whether tracked files differ from it), the date, the machine, and the Python, MuJoCo,
torch and Ray versions (read from the installed packages' metadata, so nothing is imported
for a version). None where a value cannot be found.
"""

from __future__ import annotations

import os
import platform
import subprocess
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

LIBRARIES = ("mujoco", "torch", "ray")
"""The libraries whose versions are recorded beside Python's: the simulator, the networks, the workers."""
CHECKOUT = Path(__file__).resolve().parents[2]
"""The folder holding the `pcrgn` package: a git checkout's root when it runs from one (an editable install)."""


def package_version(name: str) -> str | None:
    """The installed version of distribution `name`, None when it is not installed."""
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    """Git's output for `args` in the checkout, None when it is not one or git fails."""
    if not (CHECKOUT / ".git").exists():  # an installed package: no commit of its own
        return None
    try:
        done = subprocess.run(["git", *args], cwd=CHECKOUT, capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def git_commit() -> tuple[str | None, bool | None]:
    """The checkout's commit and whether its tracked files differ from it; (None, None) outside one."""
    commit = _git("rev-parse", "HEAD")
    if commit is None:
        return None, None
    changes = _git("status", "--porcelain", "--untracked-files=no")
    return commit, None if changes is None else bool(changes)


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), else what `platform` knows of it."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def run_provenance() -> dict[str, object]:
    """The provenance of a run made now, on this machine, with this software."""
    commit, dirty = git_commit()
    return {
        "pcrgn": package_version("pcrgn"),
        "commit": commit,
        "dirty": dirty,
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count()},
        "python": platform.python_version(),
        **{library: package_version(library) for library in LIBRARIES},
    }
