"""The design guards (``design_guard``, c2algos.codesign.guard): on a surrogate that rises
linearly away from its data the guarded search stays by the data where plain GP-UCB takes the
corner; on an interior optimum it still finds it; bad values are one line; tiny runs with each
guard complete and resume exactly."""

import signal

import gymnasium as gym
import numpy as np
import pytest
from budgets import tiny_config

import c2envs  # noqa: F401
from c2algos import TD3BC
from c2algos.codesign import QSurrogate, RunConfig
from c2algos.codesign.guard import (
    DESIGN_GUARDS,
    MIN_LENGTH,
    TrustRegion,
    guarded_search,
    lcb_objective,
)
from c2algos.codesign.search import optuna_search
from c2bench import CoDesignRun, RunDirectory, run_codesign
from c2bench.run import Interrupted

LOW, HIGH = np.full(3, 0.5), np.full(3, 1.5)  # the Ant's scales, in three dimensions
DATA = np.random.default_rng(0).uniform(0.9, 1.1, size=(8, 3))  # designs trained on: no size


class Twins:
    """Two critic heads that agree on the data and part linearly away from it (slope 3), on a
    common part that rises along overall size (slope 1 per coordinate): Q1 is what GP-UCB sees
    unguarded."""

    def __init__(self, common, spread=3.0):
        self.common, self.spread = common, spread

    def heads(self, designs):
        designs = np.atleast_2d(designs)
        dist = np.linalg.norm(designs[:, None, :] - DATA[None], axis=-1).min(axis=1)
        common = self.common(designs)
        return np.stack([common + self.spread * dist, common - self.spread * dist], axis=1)

    def __call__(self, designs):
        return self.heads(designs)[:, 0]


def rising(designs):
    return designs.sum(axis=1)


def search(objective, low=LOW, high=HIGH, seed=0, n_random=10, n_guided=10):
    return optuna_search(
        objective,
        ["a", "b", "c"],
        low,
        high,
        sampler="gp-ucb",
        seed=seed,
        n_random=n_random,
        n_guided=n_guided,
        storage=None,
        study_name="s",
    ).best_design


def distance_to_data(x):
    return float(np.linalg.norm(DATA - x, axis=1).min())


def test_plain_gp_ucb_takes_the_corner_where_the_guards_stay_by_the_data():
    surrogate = Twins(rising)
    plain = search(surrogate)
    assert np.all(plain > 1.4)  # the all-max corner
    assert distance_to_data(plain) > 0.5

    objective, low, high = guarded_search("twin-lcb", surrogate, LOW, HIGH, k=1.0)
    lcb = search(objective, low, high)
    assert distance_to_data(lcb) < 0.15  # the min of the twins: moving off the data costs 3

    incumbent = DATA[np.argmax(rising(DATA))]
    region = TrustRegion(length=0.5, success_tolerance=2, failure_tolerance=3)
    objective, low, high = guarded_search(
        "trust-region", surrogate, LOW, HIGH, region=region, incumbent=incumbent
    )
    boxed = search(objective, low, high)
    assert np.all(np.abs(boxed - incumbent) <= 0.25 + 1e-9)  # half the box's side
    assert np.all(boxed < 1.4)


def test_the_lcb_is_mean_minus_k_std_and_k_one_is_the_min_of_twins():
    surrogate = Twins(rising)
    x = np.array([[1.0, 1.0, 1.0], [1.5, 1.5, 1.5]])
    heads = surrogate.heads(x)
    np.testing.assert_allclose(lcb_objective(surrogate, 1.0)(x), heads.min(axis=1))
    np.testing.assert_allclose(lcb_objective(surrogate, 0.0)(x), heads.mean(axis=1))
    np.testing.assert_allclose(
        lcb_objective(surrogate, 2.0)(x), heads.mean(axis=1) - 2 * heads.std(axis=1)
    )


OPTIMUM = np.array([1.4, 0.6, 1.3])  # interior, outside the first trust region


def interior(designs):
    return -(((np.atleast_2d(designs) - OPTIMUM) ** 2).sum(axis=1))


def test_the_lcb_guard_still_finds_an_interior_optimum():
    objective, low, high = guarded_search("twin-lcb", Twins(interior, spread=0.0), LOW, HIGH, k=1)
    assert np.linalg.norm(search(objective, low, high) - OPTIMUM) < 0.05


def test_the_trust_region_walks_out_from_the_data_to_an_interior_optimum():
    # The co-design loop's use: search the box, evaluate the design, update the region.
    region = TrustRegion(length=0.5, success_tolerance=2, failure_tolerance=2)
    best = np.ones(3)
    lengths = []
    for i in range(8):
        _, low, high = guarded_search(
            "trust-region", interior, LOW, HIGH, region=region, incumbent=best
        )
        design = search(interior, low, high, seed=i, n_random=8, n_guided=6)
        assert np.all(design >= low - 1e-12) and np.all(design <= high + 1e-12)
        improved = interior(design)[0] > interior(best)[0]
        region.update(improved)
        lengths.append(region.length)
        if improved:
            best = design
    assert np.linalg.norm(best - OPTIMUM) < 0.1
    assert max(lengths) > 0.5  # grown on successes


def test_the_trust_region_grows_on_successes_and_shrinks_on_failures():
    region = TrustRegion(length=0.5, success_tolerance=2, failure_tolerance=3)
    region.update(True)
    assert region.length == 0.5 and region.successes == 1
    region.update(True)
    assert region.length == 1.0 and region.successes == 0
    for _ in range(3):
        region.update(False)
    assert region.length == 0.5 and region.failures == 0
    for _ in range(30):
        region.update(False)
    assert region.length == MIN_LENGTH
    assert TrustRegion(**region.state_dict()) == region
    # The box is clipped to the design box; without an incumbent it is centred.
    low, high = TrustRegion(length=0.5, success_tolerance=1, failure_tolerance=1).box(
        np.array([1.5, 0.5, 1.0]), LOW, HIGH
    )
    np.testing.assert_allclose(low, [1.25, 0.5, 0.75])
    np.testing.assert_allclose(high, [1.5, 0.75, 1.25])


def test_the_surrogate_heads_are_the_twin_critics_and_head_0_is_q1():
    env = gym.make("C2HalfCheetah-v0")
    model = TD3BC("MlpPolicy", env, policy_kwargs={"net_arch": [16, 16]}, seed=0, device="cpu")
    n_morph = len(env.unwrapped.morph_names)
    obs_dim = env.observation_space.shape[0]
    states = np.random.default_rng(0).normal(size=(5, obs_dim)).astype(np.float32)
    surrogate = QSurrogate(model, states, slice(obs_dim - n_morph, obs_dim))
    designs = np.random.default_rng(1).uniform(
        env.unwrapped.morph_space.low, env.unwrapped.morph_space.high, size=(4, n_morph)
    )
    heads = surrogate.heads(designs)
    assert heads.shape == (4, 2)
    np.testing.assert_allclose(heads[:, 0], surrogate(designs), rtol=1e-5, atol=1e-6)
    assert not np.allclose(heads[:, 0], heads[:, 1])  # two independently initialised critics
    env.close()


@pytest.mark.parametrize(
    ("key", "value", "allowed"),
    [
        ("design_guard", "lcb", str(list(DESIGN_GUARDS))),
        ("guard_lcb_k", -1.0, "[0.0, 100.0]"),
        ("trust_region_length", 0.0, "[0.0078125, 2.0]"),
        ("trust_region_failures", 0, "[1, inf]"),
    ],
)
def test_a_bad_guard_setting_is_one_line_naming_the_allowed_values(key, value, allowed):
    with pytest.raises(ValueError) as err:
        RunConfig(**{key: value}).validate()
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{key} = ") and allowed in message


def test_the_defaults_guard_nothing():
    config = RunConfig()
    assert config.design_guard == "none"
    assert not DESIGN_GUARDS["none"].lcb and not DESIGN_GUARDS["none"].trust_region


class StopsOnce(CoDesignRun):
    """A run that stops itself (as on SIGINT) at the first episode of ``iteration``."""

    def __init__(self, *args, iteration, **kwargs):
        super().__init__(*args, **kwargs)
        self.stop_at = iteration

    def on_episode(self, row, chunk):
        super().on_episode(row, chunk)
        if row["iteration"] == self.stop_at and row["episode"] == 0:
            self._stop_signal = signal.SIGINT


GUARDED_RUNS = [
    ("c2", "twin-lcb"),
    ("c2", "trust-region"),
    ("coadapt_tb", "twin-lcb+trust-region"),
    ("coadapt_tp", "twin-lcb+trust-region"),
]


@pytest.mark.parametrize(("method", "guard"), GUARDED_RUNS)
def test_a_tiny_guarded_run_completes_and_resumes_exactly(tmp_path, method, guard):
    config = tiny_config(
        method=method,
        design_iterations=4,
        n_initial_designs=1,
        episodes_per_design=1,
        design_guard=guard,
        trust_region_length=0.25,
        trust_region_successes=1,
        trust_region_failures=1,
    )
    run_codesign(config, tmp_path / "a", progress=False)
    reference = RunDirectory(tmp_path / "a").read_designs()
    assert [d["source"] for d in reference] == ["initial"] + ["optimized"] * 3

    with pytest.raises(Interrupted):
        StopsOnce(config, tmp_path / "b", progress=False, iteration=2).run()
    run_codesign(config, tmp_path / "b", resume=True, progress=False)
    resumed = RunDirectory(tmp_path / "b").read_designs()
    assert [d["morph"] for d in resumed] == [d["morph"] for d in reference]
    assert [d["eval_returns"] for d in resumed] == [d["eval_returns"] for d in reference]

    if "trust-region" in guard:
        # Each later design lies in the box around the best design evaluated before it.
        env = gym.make(config.env_id)
        names, space = env.unwrapped.morph_names, env.unwrapped.morph_space
        env.close()
        span = space.high - space.low
        best, length = reference[0], 0.25
        for d in reference[1:]:
            morph = np.array([d["morph"][n] for n in names])
            centre = np.array([best["morph"][n] for n in names])
            assert np.all(np.abs(morph - centre) <= length / 2 * span + 1e-6)
            improved = d["eval_return"] > best["eval_return"]
            # One success doubles the side, one failure halves it.
            length = min(2 * length, 2.0) if improved else max(length / 2, MIN_LENGTH)
            best = d if improved else best
