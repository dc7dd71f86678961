"""The co-design loop of the paper (Algorithm 1) and its baselines.

Public API: :func:`resolve_config` / :class:`RunConfig` (profiles), :data:`METHODS` /
:func:`register_method` / :class:`MethodSpec` (method registry), :class:`ConcurrentTrainer`
(the two networks and their buffers), :class:`QSurrogate` (Eq. 10), :func:`optuna_search` /
:func:`pso_search` (design search), :func:`run_codesign` / :class:`CoDesignRun` (the loop).
"""

from c2algos.codesign.config import RunConfig, available_profiles, resolve_config
from c2algos.codesign.loop import CoDesignRun, run_codesign
from c2algos.codesign.methods import LEARNERS, METHODS, MethodSpec, get_method, register_method
from c2algos.codesign.search import SearchResult, make_sampler, optuna_search, pso_search
from c2algos.codesign.surrogate import QSurrogate, policy_value
from c2algos.codesign.trainer import ConcurrentTrainer

PROFILES = available_profiles()

__all__ = [
    "LEARNERS",
    "METHODS",
    "PROFILES",
    "CoDesignRun",
    "ConcurrentTrainer",
    "MethodSpec",
    "QSurrogate",
    "RunConfig",
    "SearchResult",
    "available_profiles",
    "get_method",
    "make_sampler",
    "optuna_search",
    "policy_value",
    "pso_search",
    "register_method",
    "resolve_config",
    "run_codesign",
]
