"""The application around the C2 library: run directories, profiles, the ``c2`` CLI and the
leaderboard (``c2bench.leaderboard``).

* :func:`resolve_run` / :func:`resolve_config`: defaults + per-env facts + a profile +
  overrides -> a validated config (with :func:`resolve_run`, labelled with its profile:
  :class:`RunSettings`)
* :class:`CoDesignRun` / :func:`run_codesign`: a resumable run in a run directory
* :class:`RunDirectory`: the one owner of the run-directory format

The names are imported on first use (``from c2bench import run_codesign`` as before): importing
``c2bench`` itself imports neither torch nor the simulators, so that the ``c2`` console script
(:mod:`c2bench.console`) can install its signal handlers before they load.
"""

from __future__ import annotations

import importlib
from typing import Any

_HOMES = {
    "available_profiles": "c2bench.profiles",
    "resolve_config": "c2bench.profiles",
    "resolve_run": "c2bench.profiles",
    "CoDesignRun": "c2bench.run",
    "Interrupted": "c2bench.run",
    "run_codesign": "c2bench.run",
    "RunSettings": "c2bench.run_settings",
    "RunDataError": "c2bench.rundir",
    "RunDirectory": "c2bench.rundir",
    "RunLockedError": "c2bench.rundir",
}

__all__ = [
    "PROFILES",
    "CoDesignRun",
    "Interrupted",
    "RunDataError",
    "RunDirectory",
    "RunLockedError",
    "RunSettings",
    "available_profiles",
    "resolve_config",
    "resolve_run",
    "run_codesign",
]


def __getattr__(name: str) -> Any:
    """``PROFILES`` (the profile names, as :func:`available_profiles` lists them) and the names
    of :data:`__all__`, imported from their modules on first use and kept."""
    if name == "PROFILES":
        value = __getattr__("available_profiles")()
    elif name in _HOMES:
        value = getattr(importlib.import_module(_HOMES[name]), name)
    else:
        raise AttributeError(f"module 'c2bench' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
