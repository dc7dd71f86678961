"""Design search over an env's ``morph_space``: Optuna ask/tell studies and global-best PSO.

Both maximise a *batched* objective ``f(designs[K, d]) -> scores[K]`` (the Q-surrogate scores
many candidates in one forward pass). Samplers by name:

============  =================================================================================
gp-ucb        GP-UCB (paper, Eq. 11): optuna-integration's BoTorchSampler with a UCB candidates
              function, mean + kappa * std (kappa = 2.576 as in the official code's bayes_opt;
              the paper's kappa^1/2 is our kappa)
gp-logei      Optuna's GPSampler (Matern-5/2 ARD GP, log expected improvement)
tpe           Optuna's TPESampler
cmaes         Optuna's CmaEsSampler
random        Optuna's RandomSampler
============  =================================================================================

The first ``n_random`` trials of every sampler are uniform random (the paper's 30 random
exploration steps); they are asked as one batch so the surrogate scores them in one pass.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import optuna

BatchObjective = Callable[[np.ndarray], np.ndarray]


@dataclass
class SearchResult:
    """The best design found and every evaluated candidate."""

    best_design: np.ndarray
    best_value: float
    designs: np.ndarray
    values: np.ndarray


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
            raise ValueError("gp-ucb does not support constraints")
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


def make_sampler(
    name: str, seed: int, n_random: int, kappa: float = 2.576
) -> optuna.samplers.BaseSampler:
    """Build the sampler called ``name`` (see the module table)."""
    if name == "gp-ucb":
        from optuna_integration import BoTorchSampler

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return BoTorchSampler(
                candidates_func=ucb_candidates_func(kappa), n_startup_trials=n_random, seed=seed
            )
    if name == "gp-logei":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            return optuna.samplers.GPSampler(n_startup_trials=n_random, seed=seed)
    if name == "tpe":
        return optuna.samplers.TPESampler(n_startup_trials=n_random, seed=seed)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(n_startup_trials=n_random, seed=seed)
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    raise ValueError(
        f"unknown sampler {name!r}; choose one of gp-ucb, gp-logei, tpe, cmaes, random"
    )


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
    storage: str,
    study_name: str,
    kappa: float = 2.576,
) -> SearchResult:
    """Maximise ``objective`` with a fresh Optuna study ``study_name`` in ``storage``.

    An existing study of that name (left by an interrupted run) is replaced, so a resumed run
    repeats the search exactly.
    """
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if study_name in optuna.study.get_all_study_names(storage):
        optuna.delete_study(study_name=study_name, storage=storage)
    study = optuna.create_study(
        study_name=study_name,
        storage=storage,
        direction="maximize",
        sampler=make_sampler(sampler, seed, n_random, kappa),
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
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    designs = np.array([[t.params[n] for n in names] for t in complete])
    values = np.array([t.value for t in complete])
    best = int(np.argmax(values))
    return SearchResult(designs[best], float(values[best]), designs, values)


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
) -> SearchResult:
    """Global-best PSO (pyswarms' ``GlobalBestPSO``, Luck et al.'s settings) maximising ``objective``.

    pyswarms draws from NumPy's global generator; it is seeded here from ``seed`` and restored
    afterwards so the caller's random stream is untouched.
    """
    import logging

    import pyswarms

    logging.getLogger("pyswarms").setLevel(logging.WARNING)
    state = np.random.get_state()
    np.random.seed(seed % 2**32)
    try:
        evaluated: list[tuple[np.ndarray, np.ndarray]] = []

        def cost(x: np.ndarray) -> np.ndarray:
            values = np.asarray(objective(x), dtype=np.float64)
            evaluated.append((x.copy(), values))
            return -values  # pyswarms minimises

        optimizer = pyswarms.single.GlobalBestPSO(
            n_particles=n_particles,
            dimensions=len(low),
            options={"c1": c1, "c2": c2, "w": w},
            bounds=(np.asarray(low, float), np.asarray(high, float)),
        )
        best_cost, best_pos = optimizer.optimize(cost, iters=iterations, verbose=False)
    finally:
        np.random.set_state(state)
    designs = np.concatenate([d for d, _ in evaluated])
    values = np.concatenate([v for _, v in evaluated])
    return SearchResult(np.clip(best_pos, low, high), float(-best_cost), designs, values)
