"""The design search, fed known test functions in place of the Q-surrogate."""

import numpy as np
import optuna
import pytest

from c2algos.codesign.search import optuna_search, pso_search

LOW, HIGH = np.full(4, 0.5), np.full(4, 1.5)
OPTIMUM = np.array([1.3, 0.7, 1.1, 0.9])


def peak(designs: np.ndarray) -> np.ndarray:
    """A smooth function with its maximum (0) at OPTIMUM inside the bounds."""
    return -np.sum((np.atleast_2d(designs) - OPTIMUM) ** 2, axis=1)


def random_search_best(n: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    return float(peak(rng.uniform(LOW, HIGH, size=(n, 4))).max())


@pytest.mark.parametrize("sampler", ["gp-ucb", "gp-logei", "tpe"])
def test_optuna_search_in_bounds_and_beats_random(tmp_path, sampler):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    calls = []

    def objective(x):
        calls.append(len(x))
        return peak(x)

    result = optuna_search(
        objective,
        [f"p{i}" for i in range(4)],
        LOW,
        HIGH,
        sampler=sampler,
        seed=0,
        n_random=10,
        n_guided=15,
        storage=storage,
        study_name="s",
    )
    assert calls[0] == 10  # the random exploration steps are scored as one batch
    assert len(result.designs) == 25
    assert np.all(result.designs >= LOW) and np.all(result.designs <= HIGH)
    assert result.best_value == pytest.approx(peak(result.best_design)[0])
    assert result.best_value == result.values.max()
    # Median over seeds of random search with the same budget.
    baseline = np.median([random_search_best(25, s) for s in range(20)])
    assert result.best_value > baseline
    # The study lives in the storage, for optuna-dashboard.
    study = optuna.load_study(study_name="s", storage=storage)
    assert len(study.trials) == 25


def test_optuna_search_is_deterministic_and_replaces_a_stale_study(tmp_path):
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    kwargs = dict(
        sampler="gp-ucb", seed=3, n_random=5, n_guided=3, storage=storage, study_name="it"
    )
    names = [f"p{i}" for i in range(4)]
    first = optuna_search(peak, names, LOW, HIGH, **kwargs)
    second = optuna_search(peak, names, LOW, HIGH, **kwargs)  # same name: replaced, not appended
    np.testing.assert_allclose(first.designs, second.designs)
    assert len(optuna.load_study(study_name="it", storage=storage).trials) == 8


def test_pso_finds_the_optimum_within_bounds():
    seen = []

    def objective(x):
        seen.append(x.copy())
        return peak(x)

    state = np.random.get_state()
    result = pso_search(objective, LOW, HIGH, seed=0, n_particles=40, iterations=60)
    assert np.array_equal(np.random.get_state()[1], state[1])  # caller's RNG untouched
    allx = np.concatenate(seen)
    assert np.all(allx >= LOW - 1e-12) and np.all(allx <= HIGH + 1e-12)
    np.testing.assert_allclose(result.best_design, OPTIMUM, atol=0.05)
    assert result.best_value > random_search_best(40 * 60, 0) - 1e-3


def test_unknown_sampler_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="unknown sampler"):
        optuna_search(
            peak,
            ["a"] * 4,
            LOW,
            HIGH,
            sampler="bogus",
            seed=0,
            n_random=2,
            n_guided=0,
            storage=f"sqlite:///{tmp_path / 's.db'}",
            study_name="x",
        )
