"""The co-design loop of the paper (Algorithm 1) and its baselines, as a library.

Public API: :class:`RunConfig` (every hyperparameter, with the paper's defaults),
:data:`METHODS` / :func:`register_method` / :class:`MethodSpec` (method registry),
:data:`SEARCHES` / :func:`register_search` / :class:`SearchSpec` (design searches),
:func:`check_config` / :class:`CheckedConfig` (a config checked once against its method and env),
:class:`ConcurrentTrainer` (the two networks and their buffers), :class:`QSurrogate` (Eq. 10),
:func:`optuna_search` / :func:`pso_search` (design search) and :class:`CoDesign` (the loop,
reporting to a :class:`CoDesignCallback`). Nothing here reads or writes run directories: the
``c2bench`` package does (``c2bench.run_codesign``, ``c2bench.resolve_config``).
"""

from c2algos.codesign.config import RunConfig
from c2algos.codesign.loop import (
    CheckedConfig,
    CoDesign,
    CoDesignCallback,
    Progress,
    check_config,
    derive_seed,
    make_env,
)
from c2algos.codesign.methods import LEARNERS, METHODS, MethodSpec, get_method, register_method
from c2algos.codesign.search import (
    SEARCHES,
    SearchRequest,
    SearchResult,
    SearchSpec,
    optuna_search,
    pso_search,
    register_search,
)
from c2algos.codesign.surrogate import QSurrogate
from c2algos.codesign.trainer import ConcurrentTrainer

__all__ = [
    "LEARNERS",
    "METHODS",
    "SEARCHES",
    "CheckedConfig",
    "CoDesign",
    "CoDesignCallback",
    "ConcurrentTrainer",
    "MethodSpec",
    "Progress",
    "QSurrogate",
    "RunConfig",
    "SearchRequest",
    "SearchResult",
    "SearchSpec",
    "check_config",
    "derive_seed",
    "get_method",
    "make_env",
    "optuna_search",
    "pso_search",
    "register_method",
    "register_search",
]
