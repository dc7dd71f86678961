"""The design search, fed known test functions in place of the Q-surrogate; the GP of GP-UCB."""

import subprocess
import sys

import numpy as np
import optuna
import pytest
from scipy.optimize import approx_fprime

from c2algos.codesign import RunConfig
from c2algos.codesign.gp import _neg_log_posterior, _prior_mode, fit_gp, maximize_ucb
from c2algos.codesign.search import (
    PSO_BOUNDARIES,
    SAMPLERS,
    SEARCHES,
    GPUCBSampler,
    SamplerSpec,
    SearchRequest,
    describe_samplers,
    make_sampler,
    optuna_search,
    pso_search,
    register_sampler,
)

LOW, HIGH = np.full(4, 0.5), np.full(4, 1.5)
OPTIMUM = np.array([1.3, 0.7, 1.1, 0.9])


def peak(designs: np.ndarray) -> np.ndarray:
    """A smooth function with its maximum (0) at OPTIMUM inside the bounds."""
    return -np.sum((np.atleast_2d(designs) - OPTIMUM) ** 2, axis=1)


def random_search_best(n: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    return float(peak(rng.uniform(LOW, HIGH, size=(n, 4))).max())


@pytest.mark.parametrize("sampler", ["gp-ucb", "gp-ucb-botorch", "gp-logei", "tpe"])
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
    assert [t.value for t in study.trials] == pytest.approx(list(result.values))
    assert set(result.timing_s) == {"search", "save"}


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


PSO_IN_A_FRESH_PROCESS = """
import logging, os, sys
import numpy as np
mine = logging.StreamHandler(sys.stdout)
logging.getLogger().addHandler(mine)
from c2algos.codesign.search import pso_search
low, high = np.full(3, 0.5), np.full(3, 1.5)
f = lambda x: -((x - 0.8) ** 2).sum(1)
ours = pso_search(f, low, high, seed=4, n_particles=20, iterations=15)
assert logging.getLogger().handlers == [mine] and logging.getLogger().level == logging.WARNING
assert not os.path.exists("report.log") and "LOG_CFG" not in os.environ
import pyswarms  # the stock optimiser from the same seed, its side effects and all
np.random.seed(4)
opt = pyswarms.single.GlobalBestPSO(20, 3, {"c1": 0.5, "c2": 0.3, "w": 0.9}, bounds=(low, high))
cost, pos = opt.optimize(lambda x: -f(x), iters=15, verbose=False)
assert np.array_equal(ours.best_design, pos) and ours.best_value == -cost
assert os.path.exists("report.log")
"""


def test_pso_leaves_the_processs_logging_alone_and_matches_pyswarms(tmp_path):
    # pyswarms' Reporter replaces the root logger's handlers and opens ./report.log, at
    # import and in every optimiser, unless LOG_CFG names a config (c2algos._pyswarms).
    done = subprocess.run(
        [sys.executable, "-c", PSO_IN_A_FRESH_PROCESS],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr


def test_unknown_sampler_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="unknown sampler 'bogus'.*gp-ucb"):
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


def test_one_sampler_registry_builds_help_and_errors():
    assert list(SAMPLERS)[:2] == ["gp-ucb", "gp-ucb-botorch"]
    assert {"gp-logei", "tpe", "cmaes", "random"} <= set(SAMPLERS)
    assert isinstance(make_sampler("gp-ucb", seed=0, n_random=5, kappa=1.0), GPUCBSampler)
    help_lines = describe_samplers().splitlines()
    assert len(help_lines) == len(SAMPLERS)
    assert all(line.split()[0] in SAMPLERS for line in help_lines)
    with pytest.raises(ValueError, match="already registered"):
        register_sampler(SamplerSpec("tpe", "again", SAMPLERS["tpe"].build))
    spec = SamplerSpec(
        "uniform", "a user's sampler", lambda s, n, k: optuna.samplers.RandomSampler(seed=s)
    )
    register_sampler(spec)
    try:
        result = optuna_search(
            peak, list("abcd"), LOW, HIGH, sampler="uniform", seed=0, n_random=4, n_guided=4,
            storage=None, study_name="u",
        )  # fmt: skip
        assert len(result.values) == 8 and "uniform" in describe_samplers()
    finally:
        del SAMPLERS["uniform"]


def test_gp_ucb_sampler_minimises_too_and_handles_log_parameters():
    study = optuna.create_study(
        direction="minimize", sampler=GPUCBSampler(n_startup_trials=8, seed=0)
    )
    study.optimize(lambda t: (np.log10(t.suggest_float("lr", 1e-5, 1e-1, log=True)) + 3) ** 2, 20)
    assert all(1e-5 <= t.params["lr"] <= 1e-1 for t in study.trials)
    assert abs(np.log10(study.best_params["lr"]) + 3) < 0.3
    with pytest.raises(ValueError, match="kappa"):
        GPUCBSampler(kappa=-1.0)


def smooth(x):
    return np.sin(3 * x[:, 0]) + np.cos(2 * x[:, 1]) + 0.5 * x[:, 2]


def test_gp_gradients_match_finite_differences():
    rng = np.random.default_rng(0)
    x = rng.random((25, 3))
    y = smooth(x)
    y = (y - y.mean()) / y.std()
    theta = _prior_mode(3) + rng.normal(0, 0.3, 5)
    numeric = approx_fprime(theta, lambda t: _neg_log_posterior(t, x, y)[0], 1e-6)
    np.testing.assert_allclose(_neg_log_posterior(theta, x, y)[1], numeric, rtol=1e-3, atol=1e-4)
    gp = fit_gp(x, smooth(x))
    points = rng.random((4, 3))
    _, grad = gp.ucb(points, 2.0)
    numeric = np.array(
        [approx_fprime(p, lambda q: gp.ucb(q[None], 2.0)[0][0], 1e-7) for p in points]
    )
    np.testing.assert_allclose(grad, numeric, rtol=1e-3, atol=1e-5)


def test_gp_fits_interpolates_and_is_uncertain_away_from_data():
    rng = np.random.default_rng(1)
    x, test = rng.random((40, 3)), rng.random((200, 3))
    gp = fit_gp(x, smooth(x))
    mean, std = gp.posterior(test)
    truth = smooth(test)
    predicted = mean * smooth(x).std() + smooth(x).mean()  # back from standardised units
    assert np.sqrt(np.mean((predicted - truth) ** 2)) < 0.1 * truth.std()
    _, std_train = gp.posterior(x)
    _, std_far = gp.posterior(np.full((1, 3), 3.0))
    assert std_train.mean() < std.mean()  # smaller at the data than between
    assert std_far[0] > 0.9  # prior std 1 far from the data
    ucb, _ = gp.ucb(test, 2.576)
    np.testing.assert_allclose(ucb, mean + 2.576 * std)  # GP-UCB: mean + kappa * std
    warm = fit_gp(x, smooth(x), warm_start=gp.theta)
    np.testing.assert_allclose(warm.theta, gp.theta, atol=1e-3)
    best = maximize_ucb(gp, 2.576, np.random.default_rng(0), raw_samples=256)
    assert np.all((best >= 0) & (best <= 1))
    raw_ucb, _ = gp.ucb(np.random.default_rng(0).random((256, 3)), 2.576)
    assert gp.ucb(best[None], 2.576)[0][0] >= raw_ucb.max() - 1e-9


def test_pso_boundary_nearest_reaches_the_bound_where_periodic_does_not():
    # A monotone objective: its maximum is the all-max corner.
    def monotone(x):
        return x.sum(axis=1)

    kwargs = dict(seed=0, n_particles=20, iterations=30)
    periodic = pso_search(monotone, LOW, HIGH, **kwargs)
    assert periodic.best_design.max() < HIGH[0] - 0.02  # wraps around: never settles on it
    for boundary in ("nearest", "reflective", "shrink", "intermediate"):
        bounded = pso_search(monotone, LOW, HIGH, boundary=boundary, **kwargs)
        assert np.all(bounded.designs >= LOW - 1e-12) and np.all(bounded.designs <= HIGH + 1e-12)
        assert bounded.best_value > periodic.best_value
    nearest = pso_search(monotone, LOW, HIGH, boundary="nearest", **kwargs)
    np.testing.assert_allclose(nearest.best_design, HIGH)
    # The config's pso_boundary reaches the swarm through the registered "pso" search.
    config = RunConfig(pso_boundary="nearest", pso_particles=20, pso_iterations=30)
    request = SearchRequest(
        config=config,
        iteration=5,
        low=LOW,
        high=HIGH,
        names=list("abcd"),
        rng=np.random.default_rng(0),
        seed=0,
        surrogate=monotone,
    )
    np.testing.assert_allclose(SEARCHES["pso"].propose(request), HIGH)
    assert RunConfig().pso_boundary == "periodic"  # pyswarms' and Luck et al.'s default


def test_a_bad_pso_boundary_is_one_line_naming_the_strategies():
    with pytest.raises(ValueError) as err:
        RunConfig(pso_boundary="clip").validate()
    message = str(err.value)
    assert "\n" not in message and "pso_boundary = 'clip' must be one of" in message
    assert all(name in message for name in PSO_BOUNDARIES)
    with pytest.raises(ValueError, match="unknown PSO boundary 'clip'; choose one of"):
        pso_search(peak, LOW, HIGH, seed=0, boundary="clip")
