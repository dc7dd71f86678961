"""Design search over an env's ``morph_space``: Optuna ask/tell studies and global-best PSO.

Both maximise a *batched* objective ``f(designs[K, d]) -> scores[K]`` (the Q-surrogate scores
many candidates in one forward pass). A method names its search in :data:`SEARCHES` (name,
what it needs, how it proposes a design: a :class:`SearchSpec`), so a new search strategy is
one :func:`register_search` call::

    register_search(SearchSpec("corner", "the best corner of the box", "optimized", True,
                               lambda r: best_corner(r.surrogate, r.low, r.high)))
 Optuna samplers are named in one registry,
:data:`SAMPLERS` (name, description, builder), which configuration validation, help text and
error messages read; :func:`register_sampler` adds one. ``gp-ucb`` (the paper's Eq. 11) is
:class:`GPUCBSampler`, GP-UCB ``mean + kappa * std`` on the small GP of
:mod:`c2algos.codesign.gp` (BoTorch's default model, fitted with warm-started hyperparameters);
``gp-ucb-botorch`` is the same acquisition through optuna-integration's ``BoTorchSampler``
(slower; kept as the reference). kappa = 2.576 as in the official code's ``bayes_opt`` (the
paper's kappa^1/2 is our kappa).

What a surrogate-based search (``needs_surrogate``: ``bo``, ``pso``) sees can be guarded by
the config's ``design_guard``, a key of :data:`c2algos.codesign.guard.DESIGN_GUARDS` (the twin
critics' lower bound, a TuRBO trust region around the best design so far): the loop hands the
search a guarded objective and box in its :class:`SearchRequest`, so every search of this
registry takes every guard.

The first ``n_random`` trials of every sampler are uniform random (the paper's 30 random
exploration steps); they are asked as one batch so the surrogate scores them in one pass. The
study runs in memory and is written to ``storage`` (for optuna-dashboard) once, at the end.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import optuna
from optuna.distributions import BaseDistribution, FloatDistribution
from optuna.trial import FrozenTrial, TrialState
from threadpoolctl import threadpool_limits

import c2algos._pyswarms as _pyswarms
from c2algos.codesign.gp import fit_gp, maximize_ucb
from c2algos.codesign.records import SOURCE_OPTIMIZED, SOURCE_RANDOM, SOURCE_SEQUENCE
from c2algos.codesign.registry import register
from c2algos.codesign.studies import fresh_study, quiet_optuna

__all__ = [
    "PSO_BOUNDARIES",
    "SAMPLERS",
    "SEARCHES",
    "GPUCBSampler",
    "SamplerSpec",
    "SearchRequest",
    "SearchResult",
    "SearchSpec",
    "describe_samplers",
    "make_sampler",
    "optuna_search",
    "pso_search",
    "register_sampler",
    "register_search",
]

BatchObjective = Callable[[np.ndarray], np.ndarray]

#: pyswarms' boundary strategies (``GlobalBestPSO(bh_strategy=...)``, pyswarms 1.3.0): what a
#: particle that leaves the design box becomes. ``periodic`` (pyswarms' default, and Luck et
#: al.'s code, which keeps it) wraps it to the other side, so the swarm rarely settles on a bound.
PSO_BOUNDARIES: dict[str, str] = {
    "periodic": "re-enters on the opposite side of the box (pyswarms' default, Luck et al.'s)",
    "nearest": "moved to the nearest bound",
    "reflective": "mirrored from the bound back into the box",
    "shrink": "its velocity shrunk so that it lands on the bound",
    "random": "moved to a uniformly random point between the bounds",
    "intermediate": "moved half-way between its last position and the bound it crossed",
}


@dataclass
class SearchResult:
    """The best design found, every evaluated candidate, and where the time went (seconds)."""

    best_design: np.ndarray
    best_value: float
    designs: np.ndarray
    values: np.ndarray
    timing_s: dict[str, float] = field(default_factory=dict)


class GPUCBSampler(optuna.samplers.BaseSampler):
    """GP-UCB (Srinivas et al., 2010; the paper's Eq. 11) as an Optuna sampler.

    Each trial after the first ``n_startup_trials`` maximises ``mean + kappa * std`` of a GP
    fitted to the completed trials (:func:`c2algos.codesign.gp.fit_gp`: BoTorch's default
    model, hyperparameters warm-started from the previous trial's fit); the startup trials and
    parameters outside the float search space are sampled by a ``RandomSampler``. Single
    objective; running trials are not modelled.

    Args:
        kappa: exploration weight (>= 0).
        n_startup_trials: completed trials before the GP is used.
        seed: seed of the random trials and of the acquisition's raw samples.
        raw_samples: random points scored to start the acquisition's optimisation.
        restarts: starts refined by L-BFGS-B.
    """

    def __init__(
        self,
        *,
        kappa: float = 2.576,
        n_startup_trials: int = 10,
        seed: int | None = None,
        raw_samples: int = 1024,
        restarts: int = 8,
    ) -> None:
        if not kappa >= 0.0:
            raise ValueError(f"kappa must be >= 0 (in [0, inf)), got {kappa}")
        if n_startup_trials < 1:
            raise ValueError(f"n_startup_trials must be >= 1, got {n_startup_trials}")
        self.kappa = float(kappa)
        self.n_startup_trials = int(n_startup_trials)
        self.raw_samples = int(raw_samples)
        self.restarts = int(restarts)
        self._random = optuna.samplers.RandomSampler(seed=seed)
        self._rng = np.random.default_rng(seed)
        self._theta: np.ndarray | None = None  # the last fit's hyperparameters (warm start)

    def reseed_rng(self) -> None:
        self._random.reseed_rng()
        self._rng = np.random.default_rng()

    def infer_relative_search_space(
        self, study: optuna.Study, trial: FrozenTrial
    ) -> dict[str, BaseDistribution]:
        trials = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        space = optuna.search_space.intersection_search_space(trials)
        return {
            name: dist
            for name, dist in space.items()
            if isinstance(dist, FloatDistribution) and dist.step is None and not dist.single()
        }

    def sample_relative(
        self,
        study: optuna.Study,
        trial: FrozenTrial,
        search_space: dict[str, BaseDistribution],
    ) -> dict[str, Any]:
        if not search_space:
            return {}
        if len(study.directions) > 1:
            raise ValueError("gp-ucb optimises a single objective")
        trials = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        if len(trials) < self.n_startup_trials:
            return {}
        names = list(search_space)
        unit = np.array([[_to_unit(t.params[n], search_space[n]) for n in names] for t in trials])
        values = np.array([t.value for t in trials], dtype=np.float64)
        if study.direction == optuna.study.StudyDirection.MINIMIZE:
            values = -values
        # Matrices of a few dozen rows: BLAS threads only contend (many-fold slower on a busy
        # machine), so the GP runs on one.
        with threadpool_limits(limits=1, user_api="blas"):
            gp = fit_gp(unit, values, warm_start=self._theta)
            best = maximize_ucb(gp, self.kappa, self._rng, self.raw_samples, self.restarts)
        self._theta = gp.theta
        return {n: _from_unit(u, search_space[n]) for n, u in zip(names, best, strict=True)}

    def sample_independent(
        self,
        study: optuna.Study,
        trial: FrozenTrial,
        param_name: str,
        param_distribution: BaseDistribution,
    ) -> Any:
        return self._random.sample_independent(study, trial, param_name, param_distribution)


def _to_unit(value: float, dist: FloatDistribution) -> float:
    if dist.log:
        return (np.log(value) - np.log(dist.low)) / (np.log(dist.high) - np.log(dist.low))
    return (value - dist.low) / (dist.high - dist.low)


def _from_unit(u: float, dist: FloatDistribution) -> float:
    if dist.log:
        value = float(np.exp(np.log(dist.low) + u * (np.log(dist.high) - np.log(dist.low))))
    else:
        value = float(dist.low + u * (dist.high - dist.low))
    return min(max(value, dist.low), dist.high)


def ucb_candidates_func(kappa: float) -> Callable:
    """A BoTorchSampler ``candidates_func`` maximising GP-UCB, mean + kappa * std."""

    def candidates(train_x, train_obj, train_con, bounds, pending_x):
        import torch
        from botorch.acquisition import UpperConfidenceBound
        from botorch.fit import fit_gpytorch_mll
        from botorch.models import SingleTaskGP
        from botorch.models.transforms import Normalize, Standardize
        from botorch.optim import optimize_acqf
        from gpytorch.mlls import ExactMarginalLogLikelihood

        if train_con is not None:
            raise ValueError("gp-ucb-botorch does not support constraints")
        model = SingleTaskGP(
            train_x,
            train_obj,
            input_transform=Normalize(d=train_x.shape[-1], bounds=bounds),
            outcome_transform=Standardize(m=train_obj.shape[-1]),
        )
        fit_gpytorch_mll(ExactMarginalLogLikelihood(model.likelihood, model))
        # botorch's UCB is mean + sqrt(beta) * std.
        acqf = UpperConfidenceBound(model, beta=kappa**2)
        candidate, _ = optimize_acqf(acqf, bounds=bounds, q=1, num_restarts=8, raw_samples=256)
        return candidate.detach().to(torch.float64)

    return candidates


def _botorch_ucb(seed: int, n_random: int, kappa: float) -> optuna.samplers.BaseSampler:
    from optuna_integration import BoTorchSampler

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return BoTorchSampler(
            candidates_func=ucb_candidates_func(kappa), n_startup_trials=n_random, seed=seed
        )


def _gp_logei(seed: int, n_random: int, kappa: float) -> optuna.samplers.BaseSampler:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.GPSampler(n_startup_trials=n_random, seed=seed)


@dataclass(frozen=True)
class SamplerSpec:
    """A named Optuna sampler of the design search.

    Args:
        name: the name configurations use (``search_sampler``).
        description: one line for help text and reports.
        build: ``(seed, n_random, kappa) -> sampler``; ``n_random`` random trials come first,
            ``kappa`` is GP-UCB's exploration weight (other samplers ignore it).
    """

    name: str
    description: str
    build: Callable[[int, int, float], optuna.samplers.BaseSampler]


SAMPLERS: dict[str, SamplerSpec] = {}


def register_sampler(spec: SamplerSpec, *, overwrite: bool = False) -> SamplerSpec:
    """Add ``spec`` to :data:`SAMPLERS`.

    Args:
        spec: the sampler's name, description and builder.
        overwrite: replace a sampler of the same name instead of raising.

    Raises:
        ValueError: when the name is taken and ``overwrite`` is false.
    """
    return register(SAMPLERS, spec, "sampler", overwrite)


for _spec in (
    SamplerSpec(
        "gp-ucb",
        "GP-UCB, mean + kappa * std (paper Eq. 11), on c2algos' warm-started GP",
        lambda seed, n_random, kappa: GPUCBSampler(
            kappa=kappa, n_startup_trials=n_random, seed=seed
        ),
    ),
    SamplerSpec(
        "gp-ucb-botorch",
        "GP-UCB through optuna-integration's BoTorchSampler (reference, slower)",
        _botorch_ucb,
    ),
    SamplerSpec(
        "gp-logei", "Optuna's GPSampler (Matern-5/2 ARD GP, log expected improvement)", _gp_logei
    ),
    SamplerSpec(
        "tpe",
        "Optuna's TPESampler",
        lambda seed, n_random, kappa: optuna.samplers.TPESampler(
            n_startup_trials=n_random, seed=seed
        ),
    ),
    SamplerSpec(
        "cmaes",
        "Optuna's CmaEsSampler",
        lambda seed, n_random, kappa: optuna.samplers.CmaEsSampler(
            n_startup_trials=n_random, seed=seed
        ),
    ),
    SamplerSpec(
        "random",
        "Optuna's RandomSampler (uniform designs)",
        lambda seed, n_random, kappa: optuna.samplers.RandomSampler(seed=seed),
    ),
):
    register_sampler(_spec)


def describe_samplers() -> str:
    """One ``name  description`` line per registered sampler, for help text."""
    width = max(len(name) for name in SAMPLERS)
    return "\n".join(f"{name:<{width}}  {spec.description}" for name, spec in SAMPLERS.items())


def make_sampler(
    name: str, seed: int, n_random: int, kappa: float = 2.576
) -> optuna.samplers.BaseSampler:
    """Build the registered sampler called ``name``.

    Args:
        name: a key of :data:`SAMPLERS`.
        seed: the sampler's seed.
        n_random: random trials before the model-based ones.
        kappa: GP-UCB's exploration weight.

    Raises:
        ValueError: for an unknown name (listing the registered ones).
    """
    if name not in SAMPLERS:
        raise ValueError(f"unknown sampler {name!r}; choose one of {sorted(SAMPLERS)}")
    return SAMPLERS[name].build(seed, n_random, kappa)


@quiet_optuna()
def optuna_search(
    objective: BatchObjective,
    names: Sequence[str],
    low: np.ndarray,
    high: np.ndarray,
    *,
    sampler: str,
    seed: int,
    n_random: int,
    n_guided: int,
    storage: str | optuna.storages.BaseStorage | None,
    study_name: str,
    kappa: float = 2.576,
    user_attrs: Mapping[str, Any] | None = None,
) -> SearchResult:
    """Maximise ``objective`` with a fresh Optuna study, then save it as ``study_name``.

    The study runs in memory (a per-trial database write costs more than a GP-UCB step) and
    its trials are added to ``storage`` in one go; an existing study of that name (left by an
    interrupted run) is replaced, so a resumed run repeats the search exactly.

    Args:
        objective: batched objective ``designs[K, d] -> scores[K]``.
        names: the parameter names, one per design dimension.
        low: lower bounds of the design box.
        high: upper bounds.
        sampler: a key of :data:`SAMPLERS`.
        seed: the sampler's seed.
        n_random: random trials, scored as one batch.
        n_guided: model-based trials after them, one at a time.
        storage: an Optuna storage (URL or object) to save the study in, or None.
        study_name: the study's name in ``storage``.
        kappa: GP-UCB's exploration weight.
        user_attrs: user attributes of the saved study (for optuna-dashboard), whose
            objective is named ``surrogate_q``.

    Returns:
        The best design, every candidate, and ``timing_s`` (``search``, ``save``).
    """
    start = time.perf_counter()
    study = optuna.create_study(
        direction="maximize", sampler=make_sampler(sampler, seed, n_random, kappa)
    )
    dists = {
        n: optuna.distributions.FloatDistribution(float(lo), float(hi))
        for n, lo, hi in zip(names, low, high, strict=True)
    }

    def run_batch(k: int) -> None:
        trials = [study.ask(dists) for _ in range(k)]
        designs = np.array([[t.params[n] for n in names] for t in trials])
        for trial, value in zip(trials, objective(designs), strict=True):
            study.tell(trial, float(value))

    run_batch(n_random)
    for _ in range(n_guided):
        run_batch(1)
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    searched = time.perf_counter()
    if storage is not None:
        fresh_study(storage, study_name, "surrogate_q", user_attrs).add_trials(complete)
    designs = np.array([[t.params[n] for n in names] for t in complete])
    values = np.array([t.value for t in complete])
    best = int(np.argmax(values))
    timing = {"search": searched - start, "save": time.perf_counter() - searched}
    return SearchResult(designs[best], float(values[best]), designs, values, timing)


@_pyswarms.warnings_only()
def pso_search(
    objective: BatchObjective,
    low: np.ndarray,
    high: np.ndarray,
    *,
    seed: int,
    n_particles: int = 700,
    iterations: int = 250,
    c1: float = 0.5,
    c2: float = 0.3,
    w: float = 0.9,
    boundary: str = "periodic",
) -> SearchResult:
    """Global-best PSO (pyswarms' ``GlobalBestPSO``, Luck et al.'s settings), maximising.

    pyswarms draws from NumPy's global generator; it is seeded here from ``seed`` and restored
    afterwards so the caller's random stream is untouched.

    Args:
        objective: batched objective ``designs[K, d] -> scores[K]``.
        low: lower bounds of the design box.
        high: upper bounds.
        seed: seed of the swarm.
        n_particles: swarm size.
        iterations: PSO iterations.
        c1: cognitive coefficient.
        c2: social coefficient.
        w: inertia weight.
        boundary: what a particle leaving the box becomes, a key of :data:`PSO_BOUNDARIES`
            (pyswarms' ``bh_strategy``; ``periodic``, its default, cannot settle on a bound).
    """
    if boundary not in PSO_BOUNDARIES:
        raise ValueError(f"unknown PSO boundary {boundary!r}; choose one of {list(PSO_BOUNDARIES)}")
    state = np.random.get_state()
    np.random.seed(seed % 2**32)  # before the optimiser, which draws the swarm
    try:
        with _pyswarms.quiet():  # pyswarms reconfigures the process's logging unless told not to
            import pyswarms

            optimizer = pyswarms.single.GlobalBestPSO(
                n_particles=n_particles,
                dimensions=len(low),
                options={"c1": c1, "c2": c2, "w": w},
                bounds=(np.asarray(low, float), np.asarray(high, float)),
                bh_strategy=boundary,
            )
        evaluated: list[tuple[np.ndarray, np.ndarray]] = []

        def cost(x: np.ndarray) -> np.ndarray:
            values = np.asarray(objective(x), dtype=np.float64)
            evaluated.append((x.copy(), values))
            return -values  # pyswarms minimises

        best_cost, best_pos = optimizer.optimize(cost, iters=iterations, verbose=False)
    finally:
        np.random.set_state(state)
    designs = np.concatenate([d for d, _ in evaluated])
    values = np.concatenate([v for _, v in evaluated])
    return SearchResult(np.clip(best_pos, low, high), float(-best_cost), designs, values)


# ---------------------------------------------------------------------- the search registry
@dataclass
class SearchRequest:
    """What a search may use to propose the design of one design iteration.

    ``config`` is the run's :class:`~c2algos.codesign.RunConfig` (its ``search_*``, ``pso_*``
    and ``ucb_kappa`` fields); ``rng`` is the iteration's design stream (what a uniform draw
    uses), ``seed`` the search's own seed; ``surrogate`` is None when D_init is still empty.
    A search reports timings in ``timing_s`` (``"save"``: writing its study).
    """

    config: Any
    iteration: int
    low: np.ndarray
    high: np.ndarray
    names: Sequence[str]
    rng: np.random.Generator
    seed: int
    surrogate: BatchObjective | None
    sequence: Sequence[np.ndarray] = ()
    storage: str | optuna.storages.BaseStorage | None = None
    study_name: str = ""
    sampler: str = ""
    user_attrs: Mapping[str, Any] | None = None
    timing_s: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class SearchSpec:
    """A design search of :data:`SEARCHES`.

    Args:
        name: its key (``MethodSpec.search``).
        description: one line for help texts.
        source: what the design record gives as the design's ``source`` (one of
            :data:`~c2algos.codesign.records.SOURCES`, or a word of the search's own).
        needs_surrogate: whether it reads ``request.surrogate`` (without one, before any data,
            the loop takes a uniformly random design instead).
        propose: ``request -> design`` (a ``[d]`` array inside ``[low, high]``).
    """

    name: str
    description: str
    source: str
    needs_surrogate: bool
    propose: Callable[[SearchRequest], np.ndarray]


SEARCHES: dict[str, SearchSpec] = {}


def register_search(spec: SearchSpec, *, overwrite: bool = False) -> SearchSpec:
    """Add ``spec`` to :data:`SEARCHES` (a method may then name it)."""
    return register(SEARCHES, spec, "search", overwrite)


def _bayesian_optimisation(r: SearchRequest) -> np.ndarray:
    cfg = r.config
    result = optuna_search(
        r.surrogate,
        r.names,
        r.low,
        r.high,
        sampler=r.sampler,
        seed=r.seed,
        n_random=cfg.search_random_steps,
        n_guided=cfg.search_bo_steps,
        storage=r.storage,
        study_name=r.study_name,
        kappa=cfg.ucb_kappa,
        user_attrs=r.user_attrs,
    )
    r.timing_s["save"] = result.timing_s["save"]
    return result.best_design


def _particle_swarm(r: SearchRequest) -> np.ndarray:
    c = r.config
    swarm = dict(n_particles=c.pso_particles, iterations=c.pso_iterations, c1=c.pso_c1)
    swarm.update(c2=c.pso_c2, w=c.pso_w, boundary=c.pso_boundary)
    return pso_search(r.surrogate, r.low, r.high, seed=r.seed, **swarm).best_design


def _sequence(r: SearchRequest) -> np.ndarray:
    return r.sequence[r.iteration - r.config.n_initial_designs]


for _search in (
    SearchSpec(
        "bo",
        "Bayesian optimisation of the Q-surrogate with an Optuna sampler (search_sampler)",
        SOURCE_OPTIMIZED,
        True,
        _bayesian_optimisation,
    ),
    SearchSpec(
        "pso",
        "global-best PSO over the Q-surrogate (Coadapt)",
        SOURCE_OPTIMIZED,
        True,
        _particle_swarm,
    ),
    SearchSpec(
        "random",
        "a uniformly random design",
        SOURCE_RANDOM,
        False,
        lambda r: r.rng.uniform(r.low, r.high),
    ),
    SearchSpec(
        "sequence",
        "the next design of the config's design_sequence",
        SOURCE_SEQUENCE,
        False,
        _sequence,
    ),
):
    register_search(_search)
