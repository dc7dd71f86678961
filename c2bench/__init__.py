"""The application around the C2 library: run directories, profiles, the ``c2`` CLI and the
leaderboard (``c2bench.leaderboard``).

* :func:`resolve_run` / :func:`resolve_config`: defaults + per-env facts + a profile +
  overrides -> a validated config (with :func:`resolve_run`, labelled with its profile:
  :class:`RunSettings`)
* :class:`CoDesignRun` / :func:`run_codesign`: a resumable run in a run directory
* :class:`RunDirectory`: the one owner of the run-directory format
"""

from c2bench.profiles import available_profiles, resolve_config, resolve_run
from c2bench.run import CoDesignRun, Interrupted, run_codesign
from c2bench.run_settings import RunSettings
from c2bench.rundir import RunDataError, RunDirectory, RunLockedError

PROFILES = available_profiles()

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
