"""The registry of co-design methods: which learners train, how they start, how designs are chosen.

A method is a :class:`MethodSpec`: an individual learner (online, on D_ind), a population
learner (offline, on D_pop; ``None`` for a single network trained on D_pop), whether the
individual starts each design from the population's weights, and a design search. Learners are
named entries of :data:`LEARNERS` (a builder ``(env, config, device) -> SB3 model``) and searches
named entries of :data:`~c2algos.codesign.search.SEARCHES`, so a new method is one
:func:`register_method` call::

    from c2algos.codesign import MethodSpec, register_method
    register_method(MethodSpec("c2_tpe", "C2 with TPE", individual="adaptive_bc",
                               population="td3bc", search="bo", sampler="tpe"))

====================  ===============  ==========  ====  ================  =========
name                  individual       population  copy  search            notes
====================  ===============  ==========  ====  ================  =========
c2                    adaptive_bc      td3bc       yes   bo (gp-ucb)       the paper
coadapt_sp            sac              sac         yes   pso               Luck et al.
coadapt_tp            td3              td3         yes   pso
coadapt_tb            td3              td3         yes   bo (gp-ucb)
random                adaptive_bc      td3bc       yes   random            same budget
c2_pop_bcq            td3              bcq         no    bo                ablation
c2_pop_td3            td3              td3         no    bo                ablation
c2_no_copy            td3              td3bc       no    bo                ablation
c2_direct_copy        td3              td3bc       yes   bo                ablation
c2_fixed_bc           fixed_bc         td3bc       yes   bo                ablation
c2_single             td3              (single)    no    bo                ablation
c2_official           adaptive_bc      td3bc       yes   bo (gp-ucb)       official code
====================  ===============  ==========  ====  ================  =========

A method may also fix config values (``MethodSpec.settings``): ``c2_official`` is C2 with the
official code's settings where they differ from the paper (:data:`OFFICIAL_C2_SETTINGS`).
``c2 run`` applies them over the profile; an explicit ``--override`` still wins.

The population ablations follow the paper ("to ensure fairness, the individual network is
trained using TD3 and its parameters are not initialized by the population network"): compare
``c2_no_copy`` (population TD3+BC) with ``c2_pop_bcq`` and ``c2_pop_td3``. The initialisation
ablations compare ``c2_no_copy``, ``c2_direct_copy``, ``c2_fixed_bc`` and ``c2`` (adaptive).

The batch mix (``ind_pop_mix``: 10 % of each individual batch from D_pop) and the population
warm-up (``pop_warmup_episodes``: the first 3 episodes of each design collected by the
population policy without training) are what both official codes do, for C2 and Coadapt alike,
so they are config fields that apply to every method, not properties of a method.

``search = "sequence"`` takes the designs of the later iterations from the config's
``design_sequence`` (the paper's ablation protocols); a non-empty ``design_sequence`` makes
every method follow it.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import partial
from types import MappingProxyType
from typing import Any

import gymnasium as gym
from stable_baselines3.common.base_class import BaseAlgorithm

from c2algos.adaptive_bc import AdaptiveBCTD3
from c2algos.bcq import BCQ
from c2algos.codesign.config import RunConfig, field_names
from c2algos.codesign.registry import register
from c2algos.codesign.search import SEARCHES
from c2algos.sac import SAC
from c2algos.td3 import TD3
from c2algos.td3bc import TD3BC

LearnerBuilder = Callable[[gym.Env, RunConfig, str], BaseAlgorithm]


def _td3_kwargs(config: RunConfig, device: str) -> dict:
    return dict(
        learning_rate=config.learning_rate,
        buffer_size=1,  # the co-design trainer attaches its own growing buffers
        learning_starts=0,
        batch_size=config.batch_size,
        tau=config.tau,
        gamma=config.gamma,
        policy_delay=config.policy_delay,
        target_policy_noise=config.target_policy_noise,
        target_noise_clip=config.target_noise_clip,
        policy_kwargs=dict(net_arch=list(config.net_arch)),
        seed=None,
        device=device,
        precision=config.precision,
        actor_squash=config.actor_squash,
        actor_output_init=config.actor_output_init,
        grad_clamp=config.grad_clamp,
        verbose=0,
    )


def _bc_td3(env, config, device, rule=None):
    return AdaptiveBCTD3(
        "MlpPolicy",
        env,
        beta_controller=config.beta_controller(rule),
        q_normaliser=config.q_normaliser,
        **_td3_kwargs(config, device),
    )


def _td3bc(env, config, device):
    return TD3BC("MlpPolicy", env, alpha=config.alpha, **_td3_kwargs(config, device))


def _td3(env, config, device):
    return TD3("MlpPolicy", env, **_td3_kwargs(config, device))


def _off_policy_kwargs(config: RunConfig, device: str) -> dict:
    """The TD3 arguments without TD3's own (target smoothing, policy delay)."""
    kwargs = _td3_kwargs(config, device)
    for key in (
        "policy_delay",
        "target_policy_noise",
        "target_noise_clip",
        "actor_squash",
        "actor_output_init",
        "grad_clamp",
    ):
        kwargs.pop(key)
    return kwargs


def _sac(env, config, device):
    # Luck et al.: fixed entropy coefficient 0.01.
    return SAC("MlpPolicy", env, ent_coef=0.01, **_off_policy_kwargs(config, device))


def _bcq(env, config, device):
    kwargs = _off_policy_kwargs(config, device)
    # Fujimoto's VAE (750, 750) is about twice as wide as his (400, 300) actor: keep the ratio.
    kwargs["policy_kwargs"]["vae_arch"] = [2 * max(config.net_arch)] * 2
    return BCQ("MlpPolicy", env, **kwargs)


LEARNERS: dict[str, LearnerBuilder] = {
    "adaptive_bc": _bc_td3,  # the config's beta_rule
    "fixed_bc": partial(_bc_td3, rule="fixed"),
    "td3bc": _td3bc,
    "td3": _td3,
    "sac": _sac,
    "bcq": _bcq,
}


@dataclass(frozen=True)
class MethodSpec:
    """One co-design method. ``individual``/``population`` name :data:`LEARNERS` entries."""

    name: str
    description: str
    individual: str
    population: str | None
    search: str
    copy_population: bool = True
    sampler: str | None = None  # None: the config's search_sampler
    # Config values the method fixes (applied over the profile, under explicit overrides).
    settings: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for role in ("individual", "population"):
            key = getattr(self, role)
            if key is not None and key not in LEARNERS:
                raise ValueError(f"{role} = {key!r} is not a learner; known: {sorted(LEARNERS)}")
        if self.population is None and self.copy_population:
            raise ValueError("a single-network method (population=None) cannot copy the population")
        if self.search not in SEARCHES:
            raise ValueError(f"search = {self.search!r} must be one of {sorted(SEARCHES)}")
        unknown = sorted(set(self.settings) - set(field_names()))
        if unknown:
            raise ValueError(f"settings {unknown} are no config keys; known: {field_names()}")
        object.__setattr__(self, "settings", MappingProxyType(dict(self.settings)))


METHODS: dict[str, MethodSpec] = {}


def register_method(spec: MethodSpec, *, overwrite: bool = False) -> MethodSpec:
    """Add ``spec`` to :data:`METHODS` (``c2 run --method NAME`` then finds it)."""
    return register(METHODS, spec, "method", overwrite)


# Config keys that act only once the initial designs are done: the design search's settings
# (read by the searches of c2algos.codesign.search, which only the later iterations call).
SEARCH_ONLY_KEYS = (
    "alternate_random_designs",
    "design_sequence",
    "search_sampler",
    "search_random_steps",
    "search_bo_steps",
    "ucb_kappa",
    "pso_particles",
    "pso_iterations",
    "pso_c1",
    "pso_c2",
    "pso_w",
    "pso_boundary",
    "design_guard",
    "guard_lcb_k",
    "trust_region_length",
    "trust_region_successes",
    "trust_region_failures",
)
"""The config keys that only the design searches read (after the initial designs): two runs
whose configs differ only in these (and in ``method``) run the same initial designs."""


def initial_phase_key(config: Mapping[str, Any]) -> tuple[Any, ...]:
    """What determines a run's initial-design phase (its first ``n_initial_designs``
    iterations): the config (:meth:`RunConfig.to_dict`) without ``method``, the launch key
    ``device`` and :data:`SEARCH_ONLY_KEYS`, plus the method's learners (individual,
    population, copy flag). The method's search and sampler act only after the phase (an
    initial design is never searched), so ``c2`` and ``random`` share their phase and ``c2``
    and ``coadapt_tb`` (other learners) do not. Equal keys: equal records of the phase.

    Raises:
        ValueError: the config names no registered method.
    """
    spec = get_method(str(config["method"]))
    dropped = {"method", "device", *SEARCH_ONLY_KEYS}
    rest = {k: v for k, v in config.items() if k not in dropped}
    learners = (spec.individual, spec.population, spec.copy_population)
    return (learners, json.dumps(rest, sort_keys=True, default=str))


def get_method(name: str) -> MethodSpec:
    if name not in METHODS:
        raise ValueError(f"method = {name!r} must be one of {sorted(METHODS)}")
    return METHODS[name]


OFFICIAL_C2_SETTINGS: Mapping[str, Any] = MappingProxyType(
    {
        "policy_delay": 2,
        "grad_clamp": 1.0,
        "clear_ind_buffer": False,
        "alternate_random_designs": True,
        "beta_rule": "official",
        "beta_target_return": 10000.0,
        "q_normaliser": "data",
    }
)
"""The official C2 code's settings (github chenci107/c2-concurrent-networks-for-co-design,
HalfCheetah only) where they differ from the paper, as the ``c2_official`` method applies them:

* ``policy_delay`` 2 (TD3's; the paper's table lists 1);
* ``grad_clamp`` 1.0: every gradient element of both networks' actors and critics clamped to
  [-1, 1] (``RL/TD3.py`` registers the hooks);
* ``clear_ind_buffer`` off: D_ind is a sliding window never emptied (Algorithm 1 empties it at
  each new design);
* ``alternate_random_designs``: after the initial designs, optimised and uniformly random
  designs alternate (as Luck et al.'s Coadaptation does);
* ``beta_rule = "official"`` with ``beta_target_return`` 10000: beta is 0.4 plus Eq. 13's two
  terms, recomputed rather than accumulated, with the code's HalfCheetah target (on another
  robot set ``beta_target_return`` yourself: the code has no other robot);
* ``q_normaliser = "data"``: the individual's mean|Q1(s_i, a_i)| (``td3_adapt_rlkit.py``), as
  Eq. 12 writes it and as this project's default also is now; its population normalises with
  |Q1(s, pi(s))| (``td3bc_rlkit.py``), as ours does.

One deviation of the official code is *not* copied: its Bayesian optimisation maximises -Q, so it
searches for the design with the lowest surrogate value; ``c2_official`` maximises Q, as the
paper's Eq. 10 says. Also not copied: a fixed ``random_state=1`` in every BO call (each
search here draws from the run's seed). As in the official code (and in every method here),
the individual's Adam state starts fresh at each new design (:func:`~c2algos.copy_weights`). Bounds: the official HalfCheetah box is [0.5, 1.5] except
the sixth scale (front foot), [0.8, 1.5]; C2HalfCheetah-v0's box (``morph_space``) is
[0.5, 1.5] for all six, the committed runs' box, and ``c2_official`` does not change it (a
front foot at 0.5-0.8 is reachable here, not there).
"""

for _spec in (
    MethodSpec(
        "c2",
        "C2: adaptive-BC TD3 individual, TD3+BC population, GP-UCB",
        "adaptive_bc",
        "td3bc",
        "bo",
    ),
    MethodSpec(
        "coadapt_sp",
        "Coadapt: SAC networks, PSO over the Q-surrogate",
        "sac",
        "sac",
        "pso",
    ),
    MethodSpec("coadapt_tp", "Coadapt with TD3 networks and PSO", "td3", "td3", "pso"),
    MethodSpec(
        "coadapt_tb",
        "Coadapt with TD3 networks and Bayesian optimisation",
        "td3",
        "td3",
        "bo",
    ),
    MethodSpec("random", "C2 networks, uniformly random designs", "adaptive_bc", "td3bc", "random"),
    MethodSpec(
        "c2_pop_bcq",
        "ablation: population trained by BCQ",
        "td3",
        "bcq",
        "bo",
        copy_population=False,
    ),
    MethodSpec(
        "c2_pop_td3",
        "ablation: population trained by offline TD3",
        "td3",
        "td3",
        "bo",
        copy_population=False,
    ),
    MethodSpec(
        "c2_no_copy",
        "ablation: individual starts from random weights",
        "td3",
        "td3bc",
        "bo",
        copy_population=False,
    ),
    MethodSpec("c2_direct_copy", "ablation: population copied, no BC term", "td3", "td3bc", "bo"),
    MethodSpec(
        "c2_fixed_bc", "ablation: population copied, fixed BC weight", "fixed_bc", "td3bc", "bo"
    ),
    MethodSpec(
        "c2_single",
        "ablation: one TD3 network on D_pop for control and surrogate",
        "td3",
        None,
        "bo",
        copy_population=False,
    ),
    MethodSpec(
        "c2_official",
        "C2 with the official code's settings (policy delay 2, gradient clamp, D_ind kept, "
        "alternating random designs, its beta rule)",
        "adaptive_bc",
        "td3bc",
        "bo",
        settings=OFFICIAL_C2_SETTINGS,
    ),
):
    register_method(_spec)

# Methods of the mixed-space experiment (benchmarks/experiments/mixed.toml): C2's networks with
# each search of c2algos.codesign.mixed_search (importing it registers its searches).
import c2algos.codesign.mixed_search  # noqa: E402, F401

for _spec in (
    MethodSpec("c2_rf", "C2 with random-forest BO (mixed spaces)", "adaptive_bc", "td3bc", "rf-bo"),
    MethodSpec(
        "c2_rounded", "C2 with GP-UCB rounded to the grid", "adaptive_bc", "td3bc", "bo-rounded"
    ),
    MethodSpec(
        "c2_tpe_mixed", "C2 with TPE on the native mixed space", "adaptive_bc", "td3bc", "tpe-mixed"
    ),
    MethodSpec(
        "random_grid",
        "C2 networks, uniformly random valid designs",
        "adaptive_bc",
        "td3bc",
        "random-grid",
    ),
):
    register_method(_spec)
