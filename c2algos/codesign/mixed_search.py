"""Design searches on mixed spaces: stepped and categorical design variables.

A mixed design space (c2envs' ``MixedBox``, a ``Box`` with ``variables`` and ``round``) has
variables of three kinds: continuous, stepped (a grid) and categorical (a catalogue, valued
by the choice's index). These searches return only valid designs (on every grid, a
catalogue index); on a plain ``Box`` every variable is continuous and they work too.

===============  ===============================================================================
search           how it proposes a design
===============  ===============================================================================
``bo-rounded``   the ``bo`` search (its Optuna sampler, ``search_sampler``: GP-UCB by default) on
                 the continuous relaxation, each candidate scored at its nearest valid design
                 and the best one rounded: the rounded GP-UCB baseline
``pso-rounded``  global-best PSO on the relaxation, scored and returned rounded likewise
``tpe-mixed``    Optuna's TPE on the native space (``suggest_float(step=...)`` for stepped,
                 ``suggest_categorical`` for categorical variables), ask/tell
``rf-bo``        random-forest BO as the paper proposes ("replacing GP-BO with random-forest BO"):
                 a SMAC-style random forest (scikit-learn's trees, the ``[rf]`` extra), mean and spread
                 across its trees, UCB ``mean + kappa * std`` maximised over random valid
                 designs and the one-step neighbours of the best ones
``random-grid``  a uniformly random valid design (each variable uniform over its values)
===============  ===============================================================================

Importing this module registers them in :data:`~c2algos.codesign.search.SEARCHES`
(:mod:`c2algos.codesign.methods` imports it, before the methods that name them).

Each uses the config's budget like ``bo``: ``search_random_steps`` random designs scored as
one batch, then ``search_bo_steps`` guided ones (PSO: ``pso_particles`` x
``pso_iterations``); ``ucb_kappa`` is the exploration weight of ``rf-bo``. The design space
is read from the run's env (``config.env_id``, ``config.env_kwargs``), built once per process.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import optuna
from optuna.trial import TrialState

from c2algos.codesign.records import SOURCE_OPTIMIZED, SOURCE_RANDOM
from c2algos.codesign.search import (
    SearchRequest,
    SearchSpec,
    _bayesian_optimisation,
    _particle_swarm,
    register_search,
)
from c2algos.codesign.studies import quiet_optuna

__all__ = [
    "MIXED_SEARCHES",
    "MixedSpace",
    "rf_bo_search",
    "space_of",
    "tpe_search",
]

#: Trees of the random forest (SMAC3's default: 10; sklearn's per-tree cost dominates a step).
RF_TREES = 10
#: Random valid designs scored by the acquisition at each rf-bo step.
RF_CANDIDATES = 1000
#: Best designs so far whose one-step neighbours are scored too (SMAC's local search).
RF_LOCAL_STARTS = 5


@dataclass(frozen=True, eq=False)
class MixedSpace:
    """The variables of a design space: for each dimension its kind, range and values."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    values: tuple[np.ndarray | None, ...]  # allowed values (None: continuous)
    steps: tuple[float | None, ...]

    @classmethod
    def of(cls, space: Any, names: Sequence[str]) -> MixedSpace:
        """From a c2envs ``MixedBox`` (its ``variables``) or a plain ``Box`` (all continuous)."""
        low = np.asarray(space.low, dtype=np.float64)
        high = np.asarray(space.high, dtype=np.float64)
        variables = getattr(space, "variables", None)
        if variables is None:
            n = len(low)
            return cls(tuple(names), ("continuous",) * n, low, high, (None,) * n, (None,) * n)
        return cls(
            tuple(v.name for v in variables),
            tuple(v.kind for v in variables),
            low,
            high,
            tuple(v.values for v in variables),
            tuple(v.step for v in variables),
        )

    def round(self, x: np.ndarray) -> np.ndarray:
        """The nearest valid designs to ``x`` (``[d]`` or ``[K, d]``).

        A grid's values are ``round(low + k * step, 12)`` (a categorical's: ``k``), as
        :attr:`c2envs.morphology.DesignVariable.values` computes them, so the result is
        exactly one of them; vectorised, since PSO rounds every particle of every iteration.
        """
        arr = np.clip(np.array(x, dtype=np.float64), self.low, self.high)
        discrete = self._discrete
        if discrete.any():
            low, step = self.low[discrete], self._step[discrete]
            k = np.rint((arr[..., discrete] - low) / step)
            arr[..., discrete] = np.round(low + k * step, 12)
        return arr

    @functools.cached_property
    def _discrete(self) -> np.ndarray:
        return np.array([v is not None for v in self.values], dtype=bool)

    @functools.cached_property
    def _step(self) -> np.ndarray:
        return np.array(
            [
                1.0 if k == "categorical" else (s or 1.0)
                for k, s in zip(self.kinds, self.steps, strict=True)
            ]
        )

    def sample(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """``k`` uniformly random valid designs."""
        out = np.empty((k, len(self.low)))
        for i, values in enumerate(self.values):
            if values is None:
                out[:, i] = rng.uniform(self.low[i], self.high[i], size=k)
            else:
                out[:, i] = values[rng.integers(len(values), size=k)]
        return out

    def neighbours(self, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The designs one step from ``x``: a stepped variable one grid step up or down, a
        categorical another choice, a continuous one moved by 10 % of its range."""
        out = []
        for i, values in enumerate(self.values):
            if values is None:
                moved = x.copy()
                moved[i] += rng.normal(0.0, 0.1 * (self.high[i] - self.low[i]))
                out.append(moved)
                continue
            at = int(np.argmin(np.abs(values - x[i])))
            others = (
                [j for j in range(len(values)) if j != at]
                if self.kinds[i] == "categorical"
                else [j for j in (at - 1, at + 1) if 0 <= j < len(values)]
            )
            for j in others:
                moved = x.copy()
                moved[i] = values[j]
                out.append(moved)
        return self.round(np.array(out)) if out else np.empty((0, len(x)))

    def valid(self, x: np.ndarray) -> bool:
        """Whether ``x`` is a valid design."""
        x = np.asarray(x, dtype=np.float64)
        return bool(np.all((x >= self.low) & (x <= self.high))) and bool(
            np.allclose(self.round(x), x, rtol=0.0, atol=1e-9)
        )


@functools.lru_cache(maxsize=16)
def _space_of_env(env_id: str, env_kwargs_json: str) -> tuple[Any, tuple[str, ...]]:
    import gymnasium as gym

    env = gym.make(env_id, **json.loads(env_kwargs_json))
    try:
        return env.unwrapped.morph_space, tuple(env.unwrapped.morph_names)
    finally:
        env.close()


def space_of(request: SearchRequest) -> MixedSpace:
    """The design space of the request's run (its env built once per process and id)."""
    cfg = request.config
    kwargs = json.dumps(dict(getattr(cfg, "env_kwargs", {}) or {}), sort_keys=True, default=str)
    space, names = _space_of_env(cfg.env_id, kwargs)
    return MixedSpace.of(space, names)


def _rounded(objective: Any, space: MixedSpace) -> Any:
    return lambda designs: objective(space.round(designs))


def _rounded_search(search: Any) -> Any:
    """``search`` on the continuous relaxation, each candidate scored and the result returned
    rounded onto the grid (``bo-rounded``, ``pso-rounded``)."""

    def rounded(r: SearchRequest) -> np.ndarray:
        space = space_of(r)
        return space.round(search(replace(r, surrogate=_rounded(r.surrogate, space))))

    return rounded


_bo_rounded = _rounded_search(_bayesian_optimisation)
_pso_rounded = _rounded_search(_particle_swarm)


@quiet_optuna()
def tpe_search(
    objective: Any, space: MixedSpace, *, seed: int, n_random: int, n_guided: int
) -> tuple[np.ndarray, float]:
    """Maximise ``objective`` with Optuna's TPE on the native mixed space (ask/tell).

    Stepped variables are ``FloatDistribution(low, high, step=step)``, categorical ones
    ``CategoricalDistribution`` of their indices, continuous ones ``FloatDistribution``. The
    ``n_random`` startup trials are asked as one batch. Returns the best design and its value.
    """
    sampler = optuna.samplers.TPESampler(n_startup_trials=n_random, seed=seed)
    study = optuna.create_study(direction="maximize", sampler=sampler)
    dists: dict[str, optuna.distributions.BaseDistribution] = {}
    for name, kind, lo, hi, values, step in zip(
        space.names, space.kinds, space.low, space.high, space.values, space.steps, strict=True
    ):
        if kind == "categorical":
            dists[name] = optuna.distributions.CategoricalDistribution(
                tuple(int(v) for v in values)
            )
        else:
            dists[name] = optuna.distributions.FloatDistribution(float(lo), float(hi), step=step)

    def run_batch(k: int) -> None:
        trials = [study.ask(dists) for _ in range(k)]
        designs = space.round(np.array([[t.params[n] for n in space.names] for t in trials]))
        for trial, value in zip(trials, objective(designs), strict=True):
            study.tell(trial, float(value))

    run_batch(n_random)
    for _ in range(n_guided):
        run_batch(1)
    best = study.best_trial
    assert best.state == TrialState.COMPLETE
    design = space.round(np.array([float(best.params[n]) for n in space.names]))
    return design, float(best.value)


def _tpe(r: SearchRequest) -> np.ndarray:
    cfg = r.config
    design, _ = tpe_search(
        r.surrogate,
        space_of(r),
        seed=r.seed,
        n_random=cfg.search_random_steps,
        n_guided=cfg.search_bo_steps,
    )
    return design


class _Forest:
    """SMAC3's random forest on scikit-learn's trees: :data:`RF_TREES` regression trees, each
    on a bootstrap sample, 5/6 of the features tried per split, leaves of at least 3 samples.

    The trees are fitted directly (``check_input=False``) rather than through
    ``RandomForestRegressor``, whose per-tree cloning and input checks cost several times the
    fit of a tree on a few dozen designs.
    """

    def __init__(self, seed: int) -> None:
        try:
            from sklearn.tree import DecisionTreeRegressor
        except ImportError:
            raise ImportError(
                "the rf-bo design search needs scikit-learn: pip install 'c2-codesign[rf]'"
            ) from None
        self.rng = np.random.default_rng(seed)
        self.trees = [
            DecisionTreeRegressor(
                max_features=5 / 6,
                min_samples_split=3,
                min_samples_leaf=3,
                random_state=(seed + i) % 2**32,
            )
            for i in range(RF_TREES)
        ]

    def fit(self, x: np.ndarray, y: np.ndarray) -> None:
        x = np.ascontiguousarray(x, dtype=np.float32)
        y = np.ascontiguousarray(y, dtype=np.float64)
        for tree in self.trees:
            rows = self.rng.integers(len(x), size=len(x))
            tree.fit(x[rows], y[rows], check_input=False)

    def predictions(self, x: np.ndarray) -> np.ndarray:
        """Each tree's prediction, ``[trees, K]``."""
        x = np.ascontiguousarray(x, dtype=np.float32)
        return np.stack([tree.tree_.predict(x)[:, 0] for tree in self.trees])


def rf_bo_search(
    objective: Any,
    space: MixedSpace,
    *,
    seed: int,
    n_random: int,
    n_guided: int,
    kappa: float = 2.576,
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Random-forest BO (SMAC-style) maximising ``objective`` over valid designs only.

    ``n_random`` random valid designs are scored as one batch; then, ``n_guided`` times, a
    random forest is fitted to every design scored so far (in unit coordinates), and the
    candidate with the largest ``mean + kappa * std`` (mean and standard deviation of the
    trees' predictions) among :data:`RF_CANDIDATES` random valid designs and the one-step
    neighbours of the :data:`RF_LOCAL_STARTS` best ones (not scored yet) is scored.

    Returns:
        The best design, its value, every scored design and every value.
    """
    rng = np.random.default_rng(seed)
    forest = _Forest(seed)
    span = np.where(space.high > space.low, space.high - space.low, 1.0)

    def unit(x: np.ndarray) -> np.ndarray:
        return (x - space.low) / span

    designs = space.sample(rng, max(n_random, 1))
    values = np.asarray(objective(designs), dtype=np.float64)
    for _ in range(n_guided):
        forest.fit(unit(designs), values)
        top = designs[np.argsort(values)[::-1][:RF_LOCAL_STARTS]]
        pool = [space.sample(rng, RF_CANDIDATES)] + [space.neighbours(x, rng) for x in top]
        candidates = np.unique(np.concatenate(pool), axis=0)
        seen = {tuple(np.round(x, 9)) for x in designs}
        fresh = np.array([tuple(np.round(x, 9)) not in seen for x in candidates])
        if not fresh.any():
            break  # every candidate scored already (a tiny space)
        candidates = candidates[fresh]
        per_tree = forest.predictions(unit(candidates))
        ucb = per_tree.mean(axis=0) + kappa * per_tree.std(axis=0)
        chosen = candidates[int(np.argmax(ucb))][None]
        designs = np.concatenate([designs, chosen])
        values = np.concatenate([values, np.asarray(objective(chosen), dtype=np.float64)])
    best = int(np.argmax(values))
    return designs[best].copy(), float(values[best]), designs, values


def _rf_bo(r: SearchRequest) -> np.ndarray:
    cfg = r.config
    design, *_ = rf_bo_search(
        r.surrogate,
        space_of(r),
        seed=r.seed,
        n_random=cfg.search_random_steps,
        n_guided=cfg.search_bo_steps,
        kappa=cfg.ucb_kappa,
    )
    return design


def _random_grid(r: SearchRequest) -> np.ndarray:
    return space_of(r).sample(r.rng, 1)[0]


#: The mixed-space searches (registered in :data:`~c2algos.codesign.search.SEARCHES` below).
MIXED_SEARCHES = (
    SearchSpec(
        "bo-rounded",
        "bo (search_sampler, GP-UCB by default) on the relaxation, rounded to the grid",
        SOURCE_OPTIMIZED,
        True,
        _bo_rounded,
    ),
    SearchSpec(
        "pso-rounded",
        "global-best PSO on the relaxation, rounded to the grid",
        SOURCE_OPTIMIZED,
        True,
        _pso_rounded,
    ),
    SearchSpec(
        "tpe-mixed",
        "Optuna's TPE on the native stepped/categorical space (ask/tell)",
        SOURCE_OPTIMIZED,
        True,
        _tpe,
    ),
    SearchSpec(
        "rf-bo",
        "random-forest BO (SMAC-style forest, UCB; the [rf] extra: scikit-learn)",
        SOURCE_OPTIMIZED,
        True,
        _rf_bo,
    ),
    SearchSpec(
        "random-grid",
        "a uniformly random valid design of a mixed space",
        SOURCE_RANDOM,
        False,
        _random_grid,
    ),
)

for _search in MIXED_SEARCHES:
    register_search(_search)
