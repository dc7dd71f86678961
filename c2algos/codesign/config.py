"""The co-design run's configuration: one dataclass, one field per hyperparameter.

Every field carries its default (the paper's value: its appendix table, Algorithm 1 and the
reference code's schedule; where an algorithm of c2algos has the same setting, its own
constructor's default, read with :func:`default_of`, so each default has one source), its allowed range or choices and a one-line doc, in the style of
CleanRL's ``Args``. Validation, ``c2 run --help`` and the profiles (which list only what
differs from these defaults) all read this one field list, so a new hyperparameter is one
``hp(...)`` line here::

    exploration_noise: float = hp(0.1, "std of the Gaussian exploration noise", low=0.0)

A config is frozen and checks itself when it is made, on every path: ``RunConfig(...)``,
:meth:`RunConfig.from_dict` (a mapping, e.g. a run's saved config), a profile with overrides
(``c2bench.resolve_run``, which ends in :meth:`~RunConfig.from_dict`) and
``dataclasses.replace`` all run :meth:`RunConfig.validate` once, which names the first bad
field, its value and what is allowed. What needs more than the config (the method's spec, the
env's design space: the initial designs and the design sequence within its bounds) is checked
once per run by :func:`c2algos.codesign.check_config`, whose result the loop reads.

Registries that name things (samplers, beta rules, ...) are read at validation time, so a
sampler registered by a user is valid as soon as it is registered; the method name is checked by
``get_method`` in :func:`~c2algos.codesign.check_config` (the method registry builds its
learners from this config and is not imported here).

A field added after runs were saved whose default is not what those runs did carries a
``legacy`` value: :meth:`RunConfig.from_saved` reads a saved config that lacks the key with it,
so an old saved config still says what ran.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import reprlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from c2algos.adaptive_bc import AdaptiveBCTD3
from c2algos.beta import BetaController
from c2algos.codesign.guard import MAX_LENGTH, MIN_LENGTH
from c2algos.codesign.search import optuna_search, pso_search
from c2algos.td3bc import TD3BC

_MISSING = dataclasses.MISSING

# The largest integer a field takes: what NumPy and torch index and count with (int64).
MAX_INT = 2**63 - 1
# The widest hidden layer of net_arch: far above any published setting (the paper's 200, SB3's
# 400), yet small enough that twin critics, targets and Adam's state fit in a few GB.
MAX_LAYER_WIDTH = 4096


class _ShortRepr(reprlib.Repr):
    def repr_int(self, x: int, level: int) -> str:
        text = repr(x)
        if len(text) <= self.maxlong:
            return text
        return f"{text[:12]}...{text[-12:]} ({len(text.lstrip('-'))} digits)"


# Values in error messages: a 100 MB string or a 1000-digit integer is cut, not echoed whole.
_SHORT = _ShortRepr()
_SHORT.maxstring = _SHORT.maxother = 80
_SHORT.maxlong = 40
_SHORT.maxlist = _SHORT.maxtuple = _SHORT.maxdict = _SHORT.maxset = 12
_SHORT.maxlevel = 3


def short_repr(value: Any) -> str:
    """``repr(value)`` for an error message, cut to about 100 characters (long strings, long
    lists, huge integers: ``'aaaa...aaaa'``, ``[1, 2, ...]``, ``1234...6789``)."""
    try:
        return _SHORT.repr(value)
    except ValueError:  # an int beyond Python's digit limit for str()
        return f"<an integer of {value.bit_length()} bits>"


def default_of(owner: Callable[..., Any], name: str) -> Any:
    """The default of parameter ``name`` in ``owner``'s signature (a class or a function)."""
    return inspect.signature(owner).parameters[name].default


def hp(
    default: Any,
    doc: str,
    *,
    low: float | None = None,
    high: float | None = None,
    open_low: bool = False,
    choices: Callable[[], Sequence[str]] | Sequence[str] | None = None,
    kind: type | None = None,
    legacy: Any = _MISSING,
) -> Any:
    """A config field: ``default``, a one-line ``doc`` and its allowed values.

    Args:
        default: the paper's value (lists and dicts are copied per instance).
        doc: one line for ``--help`` and error messages.
        low: smallest allowed number (inclusive unless ``open_low``).
        high: largest allowed number (inclusive).
        open_low: whether ``low`` itself is excluded.
        choices: allowed strings, or a function returning them (read from a registry).
        kind: the value's type where the default does not show it (``None`` defaults).
        legacy: what a saved config without this field ran with, where that is not ``default``
            (see :meth:`RunConfig.from_saved`).
    """
    meta = {
        "doc": doc,
        "low": low,
        "high": high,
        "open_low": open_low,
        "choices": choices,
        "kind": kind or type(default),
        "legacy": legacy,
    }
    if isinstance(default, list | dict):
        return dataclasses.field(default_factory=lambda: _copy(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _copy(value: Any) -> Any:
    if isinstance(value, list):
        return [_copy(v) for v in value]
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    return value


def _samplers() -> Sequence[str]:
    from c2algos.codesign.search import SAMPLERS

    return sorted(SAMPLERS)


def _beta_rules() -> Sequence[str]:
    from c2algos.beta import RULES

    return sorted(RULES)


def _q_normalisers() -> Sequence[str]:
    from c2algos.td3bc import Q_NORMALISERS

    return Q_NORMALISERS


def _actor_squashes() -> Sequence[str]:
    from c2algos.squash import ACTOR_SQUASHES

    return sorted(ACTOR_SQUASHES)


def _initial_design_rules() -> Sequence[str]:
    from c2algos.codesign.initial_designs import INITIAL_DESIGN_RULES

    return list(INITIAL_DESIGN_RULES)


def _pso_boundaries() -> Sequence[str]:
    from c2algos.codesign.search import PSO_BOUNDARIES

    return list(PSO_BOUNDARIES)


def _design_guards() -> Sequence[str]:
    from c2algos.codesign.guard import DESIGN_GUARDS

    return list(DESIGN_GUARDS)


def _precisions() -> Sequence[str]:
    from c2algos.precision import PRECISIONS

    return sorted(PRECISIONS)


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines a co-design run (saved whole as the run's config).

    Frozen (a changed copy: ``dataclasses.replace(config, key=value)``) and validated when
    made: an invalid value raises ``ValueError`` naming the key and its allowed range.
    """

    # --- identity
    env_id: str = hp("", "Gymnasium id of an env following the c2envs design contract")
    # Checked against the registry by get_method (resolve_config, check_config): the registry's
    # module builds its learners from this config, so this module does not import it.
    method: str = hp("c2", "co-design method (a key of c2algos.codesign.METHODS)")
    seed: int = hp(0, "seed of every random draw of the run", low=0, high=2**32 - 1)
    device: str = hp("auto", "torch device: auto, cpu, cuda or cuda:N")
    precision: str = hp(
        "fp32", "matmul precision of the networks (bf16: autocast)", choices=_precisions
    )
    env_kwargs: dict = hp({}, "keyword arguments of every gymnasium.make of the run's env")
    # --- schedule (Algorithm 1; the reference code's 5 x 300 + 15 x 100 episodes)
    episode_length: int = hp(1000, "steps per episode (TimeLimit)", low=1)
    design_iterations: int = hp(20, "design iterations, the initial designs included", low=1)
    n_initial_designs: int = hp(5, "first iterations that take the initial designs", low=0)
    initial_episodes: int = hp(300, "training episodes on each initial design", low=1)
    episodes_per_design: int = hp(100, "training episodes on each later design", low=1)
    ind_updates_per_episode: int = hp(1000, "individual gradient steps per episode", low=0)
    pop_updates_per_episode: int = hp(250, "population gradient steps per episode", low=0)
    pop_warmup_episodes: int = hp(
        3, "first episodes per design collected by the population policy, no updates", low=0
    )
    ind_pop_mix: float = hp(
        0.1, "share of each individual batch drawn from D_pop", low=0.0, high=0.99
    )
    alternate_random_designs: bool = hp(
        False, "every other optimised iteration takes a uniformly random design"
    )
    initial_designs: list = hp(
        [], "the initial designs (missing ones: drawn by initial_design_rule)"
    )
    initial_design_rule: str = hp(
        "default_then_uniform",
        "how the initial designs not listed are drawn (c2algos.codesign.initial_designs; "
        "default_then_uniform: the paper's; size_stratified: mean scale spans the box)",
        choices=_initial_design_rules,
    )
    design_sequence: list = hp([], "designs of the 'sequence' search, one per later iteration")
    # --- TD3 family (appendix table)
    batch_size: int = hp(256, "minibatch size of every gradient step", low=1)
    net_arch: list = hp(
        [200, 200, 200, 200], "hidden layer widths of actors and critics, each in [1, 4096]"
    )
    learning_rate: float = hp(3e-4, "Adam learning rate", low=0.0, high=1.0, open_low=True)
    gamma: float = hp(0.99, "discount factor", low=0.0, high=1.0, open_low=True)
    tau: float = hp(0.005, "Polyak weight of the target networks", low=0.0, high=1.0, open_low=True)
    policy_delay: int = hp(1, "critic steps per actor step", low=1)
    target_policy_noise: float = hp(0.2, "std of the target policy smoothing noise", low=0.0)
    target_noise_clip: float = hp(0.5, "clip of the target policy smoothing noise", low=0.0)
    exploration_noise: float = hp(0.1, "std of the Gaussian exploration noise", low=0.0)
    actor_squash: str = hp(
        "tanh",
        "output squashing of the TD3-family actors (inward: tanh with undamped inward gradients)",
        choices=_actor_squashes,
    )
    actor_output_init: float = hp(
        None,
        "half-width of the uniform init of the TD3-family actors' output layer (None: SB3's)",
        low=0.0,
        open_low=True,
        kind=float,
    )
    grad_clamp: float = hp(
        None,
        "element-wise clamp of every gradient of the TD3-family networks (None: none; the "
        "official code: 1.0)",
        low=0.0,
        open_low=True,
        kind=float,
    )
    ind_buffer_size: int = hp(1_000_000, "capacity of D_ind", low=1)
    pop_buffer_size: int = hp(10_000_000, "capacity of D_pop", low=1)
    init_buffer_size: int = hp(1_000_000, "capacity of D_init", low=1)
    clear_ind_buffer: bool = hp(
        True, "empty D_ind at each new design (Algorithm 1; the official code never does)"
    )
    # --- behaviour cloning (Eqs. 9, 12, 13)
    alpha: float = hp(
        default_of(TD3BC, "alpha"), "BC weight of the population's TD3+BC (Eq. 9)", low=0.0
    )
    beta_rule: str = hp(
        default_of(BetaController, "rule"),
        "update rule of the adaptive BC weight (c2algos.beta; 'paper': Eq. 13 as written)",
        choices=_beta_rules,
        legacy="paper",  # 0.1.0 had no rules: Eq. 13 as written
    )
    q_normaliser: str = hp(
        default_of(AdaptiveBCTD3, "q_normaliser"),
        "mean|Q| of the individual's actor loss (Eq. 12): 'data' over the batch's actions, "
        "'policy' over pi(s) (the population always uses 'policy', as TD3+BC)",
        choices=_q_normalisers,
        legacy="policy",
    )
    beta_init: float = hp(
        default_of(BetaController, "beta_init"),
        "BC weight of the individual at the start of a design",
        low=0.0,
    )
    beta_kp: float = hp(
        None, "proportional gain (None: the rule's; Eq. 13: 3e-5)", low=0.0, kind=float
    )
    beta_kd: float = hp(
        None, "derivative gain (None: the rule's; Eq. 13: 8e-5)", low=0.0, kind=float
    )
    beta_min: float = hp(default_of(BetaController, "beta_min"), "lower clip of beta", low=0.0)
    beta_max: float = hp(default_of(BetaController, "beta_max"), "upper clip of beta", low=0.0)
    beta_target_return: float = hp(
        5000.0,
        "R_target of Eq. 13 (rules 'paper', 'zhao', 'official'), in return units",
        kind=float,
    )
    # --- design search (Eq. 10 and the Bayesian optimisation)
    search_sampler: str = hp("gp-ucb", "sampler of the 'bo' search", choices=_samplers)
    search_random_steps: int = hp(30, "random exploration steps per design search", low=1)
    search_bo_steps: int = hp(30, "guided (BO) steps per design search", low=0)
    ucb_kappa: float = hp(
        default_of(optuna_search, "kappa"),
        "kappa of GP-UCB (mean + kappa std)",
        low=0.0,
        high=100.0,  # beyond it UCB is the std alone; near 1e308 it overflows to NaN
    )
    surrogate_states: int = hp(32, "initial states from D_init per surrogate score", low=1)
    pso_particles: int = hp(
        default_of(pso_search, "n_particles"), "PSO swarm size (Coadapt)", low=1
    )
    pso_iterations: int = hp(
        default_of(pso_search, "iterations"), "PSO iterations (Coadapt)", low=1
    )
    pso_c1: float = hp(default_of(pso_search, "c1"), "PSO cognitive weight", low=0.0)
    pso_c2: float = hp(default_of(pso_search, "c2"), "PSO social weight", low=0.0)
    pso_w: float = hp(default_of(pso_search, "w"), "PSO inertia", low=0.0)
    pso_boundary: str = hp(
        default_of(pso_search, "boundary"),
        "what a PSO particle leaving the box becomes (pyswarms' bh_strategy; periodic: "
        "pyswarms' default and Luck et al.'s, which rarely settles on a bound)",
        choices=_pso_boundaries,
    )
    design_guard: str = hp(
        "none",
        "design-side pessimism of the surrogate-based searches (c2algos.codesign.guard; none: "
        "the paper's; twin-lcb: the critic heads' lower bound; trust-region: a TuRBO box "
        "around the best design trained on)",
        choices=_design_guards,
    )
    guard_lcb_k: float = hp(
        1.0,
        "k of the twin-lcb guard, mean - k * std of the critic heads (1: the min of the twins)",
        low=0.0,
        high=100.0,
    )
    trust_region_length: float = hp(
        0.5,
        "initial side of the trust-region guard's box, a share of the design box's",
        low=MIN_LENGTH,
        high=MAX_LENGTH,
    )
    trust_region_successes: int = hp(
        2, "consecutive new best designs that double the trust region (TuRBO: 3)", low=1
    )
    trust_region_failures: int = hp(
        3, "consecutive designs without a new best that halve the trust region", low=1
    )
    # --- evaluation
    eval_episodes: int = hp(5, "deterministic evaluation episodes per design", low=1)
    eval_population: bool = hp(
        False, "also evaluate the population policy on each design (ablation figures)"
    )
    probe_designs: int = hp(
        0,
        "held-out designs scored by the surrogate and tried zero-shot by the population after "
        "each design iteration (c2algos.codesign.probe; 0: no probe)",
        low=0,
    )

    def __post_init__(self) -> None:
        self.validate()

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def beta_controller(self, rule: str | None = None) -> BetaController:
        """The individual's BC-weight controller of these settings (Eq. 13).

        Args:
            rule: a method's own rule in place of ``beta_rule`` (e.g. ``"fixed"``).
        """
        return BetaController(
            kp=self.beta_kp,
            kd=self.beta_kd,
            target_return=self.beta_target_return,
            beta_init=self.beta_init,
            beta_min=self.beta_min,
            beta_max=self.beta_max,
            rule=rule or self.beta_rule,
            episode_length=self.episode_length,
        )

    @classmethod
    def from_saved(cls, values: dict[str, Any]) -> RunConfig:
        """A validated config from a run's saved config (the run directory's): a field the saved
        config lacks (the run predates it) takes its ``legacy`` value, what that run did."""
        return cls.from_dict(saved_values(values, defaults=False))

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> RunConfig:
        """A validated config from a mapping of field values (e.g. a run's saved config)."""
        unknown = sorted(set(values) - set(field_names()))
        if unknown:
            raise ValueError(
                f"unknown config key(s) {short_repr(unknown)}; known keys: {field_names()}"
            )
        return cls(**values)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first invalid field, its value and what is allowed
        (run when the config is made: a config that exists has passed it)."""
        for f in dataclasses.fields(self):
            _check_field(f, getattr(self, f.name))
        if self.n_initial_designs > self.design_iterations:
            raise ValueError(
                f"n_initial_designs = {self.n_initial_designs} must be <= design_iterations "
                f"= {self.design_iterations}"
            )
        if self.beta_max < self.beta_min:
            raise ValueError(f"beta_max = {self.beta_max} must be >= beta_min = {self.beta_min}")
        if not self.beta_min <= self.beta_init <= self.beta_max:
            raise ValueError(
                f"beta_init = {self.beta_init} is outside [beta_min, beta_max] = "
                f"[{self.beta_min}, {self.beta_max}]"
            )
        if not self.net_arch or not all(
            _is_int(n) and 0 < n <= MAX_LAYER_WIDTH for n in self.net_arch
        ):
            # Refused here, before a network is allocated (the allocator's error otherwise).
            raise ValueError(
                f"net_arch = {short_repr(self.net_arch)} must be a non-empty list of hidden "
                f"layer widths, ints in [1, {MAX_LAYER_WIDTH}]"
            )
        for key in ("initial_designs", "design_sequence"):
            designs = getattr(self, key)
            if not all(isinstance(d, list) and all(_is_real(x) for x in d) for d in designs):
                raise ValueError(
                    f"{key} = {short_repr(designs)} must be a list of lists of finite numbers"
                )
        if self.device not in ("auto", "cpu", "cuda") and not self.device.startswith("cuda:"):
            raise ValueError(
                f"device = {short_repr(self.device)} must be auto, cpu, cuda or cuda:N"
            )


def saved_values(values: dict[str, Any], *, defaults: bool = True) -> dict[str, Any]:
    """A saved config's values with what the run did for the fields it lacks: a field's
    ``legacy`` value where it has one, else (``defaults``) its default. Nothing is validated."""
    filled = {}
    for f in dataclasses.fields(RunConfig):
        if f.name in values:
            continue
        if f.metadata["legacy"] is not _MISSING:
            filled[f.name] = f.metadata["legacy"]
        elif defaults:
            filled[f.name] = f.default if f.default is not _MISSING else f.default_factory()
    return {**values, **filled}


def field_names() -> list[str]:
    return [f.name for f in dataclasses.fields(RunConfig)]


def field_docs() -> dict[str, str]:
    """``name -> "doc (default: value; range)"`` of every field, for help texts."""
    docs = {}
    for f in dataclasses.fields(RunConfig):
        default = f.default if f.default is not _MISSING else f.default_factory()
        docs[f.name] = f"{f.metadata['doc']} (default {default!r}{_allowed(f)})"
    return docs


def _allowed(f: dataclasses.Field) -> str:
    m = f.metadata
    if m["choices"] is not None:
        choices = m["choices"]() if callable(m["choices"]) else m["choices"]
        return f"; one of {list(choices)}"
    return "" if m["low"] is None and m["high"] is None else f"; in {_range(f)}"


def _range(f: dataclasses.Field) -> str:
    m = f.metadata
    low = "-inf" if m["low"] is None else m["low"]
    high = "inf" if m["high"] is None else m["high"]
    return f"{'(' if m['open_low'] else '['}{low}, {high}]"


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return _is_int(value) or isinstance(value, float)


def _is_real(value: Any) -> bool:
    """A finite int or float (an int too large for a float is not finite)."""
    if not _is_number(value):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _check_field(f: dataclasses.Field, value: Any) -> None:
    m, kind = f.metadata, f.metadata["kind"]
    if value is None and f.default is None:
        return
    ok = {
        int: _is_int(value),
        float: _is_real(value),
        bool: isinstance(value, bool),
        str: isinstance(value, str),
        list: isinstance(value, list),
        dict: isinstance(value, dict) and all(isinstance(k, str) for k in value),
    }[kind]
    shown = short_repr(value)
    if not ok:
        if kind is float and _is_number(value):  # NaN, an infinity, an int beyond floats
            bounds = "" if m["low"] is None and m["high"] is None else f" in {_range(f)}"
            raise ValueError(f"{f.name} = {shown} must be a finite number{bounds}: {m['doc']}")
        raise ValueError(
            f"{f.name} = {shown} must be of type {kind.__name__}{_allowed(f)}: {m['doc']}"
        )
    if m["choices"] is not None:
        choices = m["choices"]() if callable(m["choices"]) else m["choices"]
        if value not in choices:
            raise ValueError(f"{f.name} = {shown} must be one of {list(choices)}")
    low, high = m["low"], m["high"]
    if kind in (int, float) and (
        (low is not None and (value < low or (m["open_low"] and value == low)))
        or (high is not None and value > high)
    ):
        raise ValueError(f"{f.name} = {shown} is outside the allowed range {_range(f)}")
    if kind is int and abs(value) > MAX_INT:
        raise ValueError(
            f"{f.name} = {shown} is too large: at most 2**63 - 1 (a 64-bit integer), in {_range(f)}"
        )
