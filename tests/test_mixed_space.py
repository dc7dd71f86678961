"""Mixed design spaces: stepped and categorical design variables, their envs and searches."""

from __future__ import annotations

import pickle
import types

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import c2envs
from c2algos.codesign.mixed_search import MixedSpace, rf_bo_search, tpe_search
from c2algos.codesign.search import SEARCHES, SearchRequest
from c2envs.mixed import MOTORS, SERVOS
from c2envs.morph_spec import MorphSpec, MorphSpecError
from c2envs.morphology import DesignVariable, MixedBox

MIXED_IDS = list(c2envs.MIXED_ENV_IDS)
STRONG, LIGHT = 2.0, 0.0


def make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, **kwargs)


# ---------------------------------------------------------------------------- the spec
def test_spec_declares_the_three_kinds() -> None:
    spec = MorphSpec.from_toml(
        """
        [thigh]
        capsules = ["thigh_geom"]
        bounds = [0.5, 1.5]
        step = 0.25
        [shin]
        capsules = ["shin_geom"]
        [motor]
        actuators = ["hip"]
        default = "stock"
        choices = [{name = "light", gear = 0.5, mass = 0.8}, {name = "stock"},
                   {name = "strong", gear = 2.0, mass = 1.5}]
        """
    )
    kinds = [v.kind for v in spec.variables]
    assert kinds == ["stepped", "continuous", "categorical"]
    assert spec.variables[0].values.tolist() == [0.5, 0.75, 1.0, 1.25, 1.5]
    assert spec.variables[2].values.tolist() == [0.0, 1.0, 2.0]
    assert spec.variables[2].default == 1.0 and spec.low.tolist() == [0.5, 0.5, 0.0]
    assert spec.high.tolist() == [1.5, 1.5, 2.0] and spec.is_mixed
    assert MorphSpec.from_dict(spec.to_dict()) == spec  # round trip


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"capsules": ["g"], "step": 0.3}, "whole number of steps of 0.3"),
        ({"capsules": ["g"], "bounds": [0.55, 1.5], "step": 0.1}, "contain 1"),
        ({"capsules": ["g"], "step": -1}, "'step' must be a number in (0, inf)"),
        ({"capsules": ["g"], "choices": [{"name": "a"}]}, "drives 'actuators' only"),
        ({"actuators": ["a"], "choices": [{"name": "a", "gear": 0}]}, "'gear' = 0"),
        ({"actuators": ["a"], "choices": [{"name": "a", "torque": 1}]}, "unknown key(s)"),
        ({"actuators": ["a"], "choices": [{"name": "a"}], "default": "b"}, "default 'b'"),
        ({"actuators": ["a"], "choices": []}, "at least one choice"),
    ],
)
def test_spec_refuses_bad_mixed_entries(table: dict, message: str) -> None:
    with pytest.raises(MorphSpecError, match=r"entry 'x'") as err:
        MorphSpec.from_dict({"x": table})
    assert message in str(err.value)


# ---------------------------------------------------------------------------- the space
def test_mixed_box_samples_only_valid_designs_and_rounds() -> None:
    space = MixedBox(
        [
            DesignVariable("a", "stepped", 0.5, 1.5, 0.1),
            DesignVariable("b", "categorical", choices=("x", "y", "z"), default=0.0),
            DesignVariable("c", "continuous", 0.5, 1.5),
        ],
        seed=0,
    )
    assert isinstance(space, spaces.Box) and space.high.tolist() == [1.5, 2.0, 1.5]
    for _ in range(50):
        m = space.sample()
        assert space.contains(m)
        assert np.isclose(m[0] * 10, round(m[0] * 10)) and m[1] in (0.0, 1.0, 2.0)
    assert not space.contains(np.array([0.55, 1.0, 1.0]))
    assert not space.contains(np.array([0.5, 1.5, 1.0]))
    np.testing.assert_array_equal(space.round([0.83, 1.6, 1.234]), [0.8, 2.0, 1.234])
    np.testing.assert_array_equal(space.round([[0.0, -1.0, 9.0]]), [[0.5, 0.0, 1.5]])


@pytest.mark.parametrize("env_id", MIXED_IDS)
def test_env_checker_passes_and_the_design_is_observed(env_id: str) -> None:
    env = make(env_id)
    u = env.unwrapped
    assert isinstance(u.morph_space, MixedBox)
    check_env(u, skip_render_check=True)
    m = u.morph_space.sample()
    obs, _ = env.reset(seed=0, options={"morph": m})
    np.testing.assert_array_equal(obs[-len(m) :], m)
    np.testing.assert_array_equal(u.morph, m)
    env.close()


@pytest.mark.parametrize("env_id", MIXED_IDS)
def test_a_design_off_the_grid_is_refused_and_changes_nothing(env_id: str) -> None:
    env = make(env_id)
    u = env.unwrapped
    env.reset(seed=0)
    before = u.morph
    off_grid = before.copy()
    off_grid[0] = 0.83
    with pytest.raises(ValueError, match=rf"{u.morph_names[0]!r} = 0.83 is not on its grid") as e:
        u.set_morph(off_grid)
    assert "0.5 to 1.5 in steps of 0.1" in str(e.value)
    not_a_choice = before.copy()
    not_a_choice[-1] = 1.5
    with pytest.raises(ValueError, match=rf"{u.morph_names[-1]!r} = 1.5 is not a catalogue"):
        env.reset(options={"morph": not_a_choice})
    with pytest.raises(ValueError, match="allowed values are 0 "):
        u.set_morph({u.morph_names[-1]: 3})
    np.testing.assert_array_equal(u.morph, before)
    assert u.pending_morph is None
    env.close()


def test_clip_morph_rounds_to_the_grid() -> None:
    env = make("C2HalfCheetahMixed-v0", clip_morph=True)
    m = env.unwrapped.validate_morph([0.83] * 6 + [1.7] * 6)
    np.testing.assert_array_equal(m, [0.8] * 6 + [2.0] * 6)
    env.close()


def test_stepped_values_are_canonical_grid_numbers() -> None:
    env = make("C2HalfCheetahMixed-v0")
    m = env.unwrapped.validate_morph([0.5 + 3 * 0.1] + [1.0] * 11)  # 0.8000000000000002
    assert m[0] == 0.8
    env.close()


# ---------------------------------------------------------------------------- physics
@pytest.mark.parametrize(
    ("env_id", "motor", "actuators", "stock_gears"),
    [
        ("C2HalfCheetahMixed-v0", "back_thigh_motor", [0], [120.0]),
        ("C2AntMixed-v0", "front_left_motor", [2, 3], [150.0, 150.0]),  # hip_1, ankle_1
    ],
)
@pytest.mark.parametrize("choice", [LIGHT, STRONG])
def test_a_motor_choice_sets_gear_and_mass_in_the_compiled_model(
    env_id: str, motor: str, actuators: list[int], stock_gears: list[float], choice: float
) -> None:
    env = make(env_id)
    u = env.unwrapped
    stock_gear, stock_mass = u.model.actuator_gear[:, 0].copy(), u.model.body_mass.copy()
    np.testing.assert_array_equal(stock_gear[actuators], stock_gears)
    env.reset(options={"morph": {motor: choice}})
    factors = MOTORS[int(choice)]
    gear, mass = u.model.actuator_gear[:, 0], u.model.body_mass
    expected = stock_gear.copy()
    expected[actuators] *= factors["gear"]
    np.testing.assert_allclose(gear, expected)
    moved = [int(u.model.jnt_bodyid[u.model.actuator_trnid[a, 0]]) for a in actuators]
    ratio = mass[1:] / stock_mass[1:]
    for body in range(1, u.model.nbody):
        want = factors["mass"] if body in moved else 1.0
        assert ratio[body - 1] == pytest.approx(want, rel=1e-9), u.model.body(body).name
    # Inertia scales with the mass: the motor's mass is in the limb's geoms.
    env.reset(options={"morph": {motor: 1.0}})
    np.testing.assert_array_equal(u.model.actuator_gear[:, 0], stock_gear)
    np.testing.assert_array_equal(u.model.body_mass, stock_mass)
    env.close()


def test_the_default_design_is_the_stock_model() -> None:
    mixed, stock = make("C2HalfCheetahMixed-v0").unwrapped, make("C2HalfCheetah-v0").unwrapped
    np.testing.assert_array_equal(mixed.model.actuator_gear, stock.model.actuator_gear)
    np.testing.assert_array_equal(mixed.model.body_mass, stock.model.body_mass)
    np.testing.assert_array_equal(mixed.model.geom_size, stock.model.geom_size)


def test_stepped_limbs_scale_the_capsules() -> None:
    env = make("C2HalfCheetahMixed-v0")
    u = env.unwrapped
    geom = u.model.geom("bthigh").id
    stock = u.model.geom_size[geom, 1]
    env.reset(options={"morph": {"back_thigh": 1.3}})
    assert u.model.geom_size[geom, 1] == pytest.approx(1.3 * stock)
    env.close()


def test_the_quadruped_servo_sets_torque_speed_and_mass() -> None:
    env = make("C2QuadrupedMixed-v0")
    u = env.unwrapped
    assert u.servo["name"] == "MG90S" and u.default_morph[-1] == 1.0
    stock = u.dimensions
    env.reset(options={"morph": {"servo": 2}})
    big = u.dimensions
    assert u._motor_args["force"] == SERVOS[2]["torque"] == big.servo_torque
    assert u._motor_args["maxVelocity"] == SERVOS[2]["speed"]
    added = 4 * (SERVOS[2]["mass"] - SERVOS[1]["mass"])
    assert big.body_mass == pytest.approx(stock.body_mass + added)
    with pytest.raises(ValueError, match="servo_torque comes from the servo catalogue"):
        make("C2QuadrupedMixed-v0", servo_torque=1.0)
    env.close()


def test_normalised_joint_velocities_follow_the_chosen_servo() -> None:
    """``normalize_joint_velocities`` divides by the speed of the servo built, not the
    constructor's: the same joint state reads ``raw / 7.5`` with the MG996R."""
    from c2envs.quadruped import _VELOCITY_SLICES

    plain = make("C2QuadrupedMixed-v0")
    scaled = make("C2QuadrupedMixed-v0", normalize_joint_velocities=True)
    for servo in (1, 2):
        raw, _ = plain.reset(seed=3, options={"morph": {"servo": servo}})
        obs, _ = scaled.reset(seed=3, options={"morph": {"servo": servo}})
        for _ in range(5):
            action = np.full(plain.action_space.shape, 0.5, dtype=np.float32)
            raw = plain.step(action)[0]
            obs = scaled.step(action)[0]
        for velocities in _VELOCITY_SLICES:
            assert np.abs(raw[velocities]).max() > 0.1
            np.testing.assert_allclose(obs[velocities], raw[velocities] / SERVOS[servo]["speed"])
    plain.close()
    scaled.close()


def test_pickling_keeps_a_mixed_design() -> None:
    env = make("C2HalfCheetahMixed-v0")
    m = env.unwrapped.morph_space.sample()
    env.unwrapped.set_morph(m)
    copy = pickle.loads(pickle.dumps(env.unwrapped))
    copy.reset(seed=0)
    np.testing.assert_array_equal(copy.morph, m)


def test_continuous_envs_keep_a_plain_box() -> None:
    for env_id in ("C2HalfCheetah-v0", "C2Ant-v0"):
        u = make(env_id).unwrapped
        assert type(u.morph_space) is spaces.Box
        assert u.validate_morph([0.8312] * len(u.morph_names))[0] == 0.8312


def test_sb3_td3_trains_on_a_mixed_env() -> None:
    from stable_baselines3 import TD3

    env = make("C2HalfCheetahMixed-v0", max_episode_steps=100)
    env.unwrapped.set_morph(env.unwrapped.morph_space.sample())
    model = TD3("MlpPolicy", env, learning_starts=100, policy_kwargs={"net_arch": [16, 16]})
    model.learn(300)
    assert model.num_timesteps == 300
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)


# ---------------------------------------------------------------------------- searches
def _space() -> MixedSpace:
    u = make("C2HalfCheetahMixed-v0").unwrapped
    return MixedSpace.of(u.morph_space, u.morph_names)


def _objective(designs: np.ndarray) -> np.ndarray:
    # Peaks at an off-grid point (0.93, ..., motor index 1.6): the best valid design rounds it.
    target = np.array([0.93] * 6 + [1.6] * 6)
    return -np.sum((np.atleast_2d(designs) - target) ** 2, axis=1)


def _request(search: str, rng_seed: int = 0) -> SearchRequest:
    config = types.SimpleNamespace(
        env_id="C2HalfCheetahMixed-v0",
        env_kwargs={},
        search_random_steps=8,
        search_bo_steps=6,
        ucb_kappa=2.576,
        pso_particles=12,
        pso_iterations=5,
        pso_c1=0.5,
        pso_c2=0.3,
        pso_w=0.9,
        pso_boundary="periodic",
        n_initial_designs=0,
    )
    space = _space()
    return SearchRequest(
        config=config,
        iteration=1,
        low=space.low,
        high=space.high,
        names=space.names,
        rng=np.random.default_rng(rng_seed),
        seed=rng_seed,
        surrogate=_objective,
        sampler="gp-ucb",
    )


@pytest.mark.parametrize(
    "search", ["bo-rounded", "pso-rounded", "tpe-mixed", "rf-bo", "random-grid"]
)
def test_each_mixed_search_returns_a_valid_design(search: str) -> None:
    env = make("C2HalfCheetahMixed-v0")
    for seed in (0, 1):
        design = SEARCHES[search].propose(_request(search, seed))
        assert env.unwrapped.morph_space.contains(design), design
        np.testing.assert_array_equal(env.unwrapped.validate_morph(design), design)


def test_rf_bo_finds_the_best_valid_design_of_a_simple_objective() -> None:
    space = _space()
    best, value, designs, values = rf_bo_search(_objective, space, seed=0, n_random=30, n_guided=60)
    assert all(space.valid(d) for d in designs) and len(designs) == 90
    assert value == values.max()
    # The optimum on the grid is 0.9 for the lengths and choice 2 for the motors.
    assert value > _objective(space.sample(np.random.default_rng(0), 200)).max()
    assert np.sum(best[6:] == 2.0) >= 4  # most motors at the best choice


def test_tpe_uses_the_native_distributions() -> None:
    space = _space()
    best, value = tpe_search(_objective, space, seed=0, n_random=10, n_guided=20)
    assert space.valid(best) and value == pytest.approx(float(_objective(best)[0]))


def test_mixed_searches_are_registered() -> None:
    for name in ("bo-rounded", "pso-rounded", "tpe-mixed", "rf-bo", "random-grid"):
        assert name in SEARCHES
    from c2algos.codesign import METHODS

    assert METHODS["c2_rf"].search == "rf-bo" and METHODS["c2_rounded"].search == "bo-rounded"


def test_the_registered_ids() -> None:
    assert MIXED_IDS == ["C2HalfCheetahMixed-v0", "C2AntMixed-v0", "C2QuadrupedMixed-v0"]
    for env_id in MIXED_IDS:
        assert env_id not in c2envs.ENV_IDS and gym.spec(env_id).max_episode_steps == 1000


def test_rf_bo_without_scikit_learn_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "sklearn.tree", None)  # as if it were not installed
    with pytest.raises(ImportError, match=r"pip install 'c2-codesign\[rf\]'"):
        rf_bo_search(_objective, _space(), seed=0, n_random=2, n_guided=1)


TINY = {
    "episode_length": 30,
    "design_iterations": 4,
    "n_initial_designs": 2,
    "initial_episodes": 1,
    "episodes_per_design": 1,
    "net_arch": [16, 16],
    "batch_size": 16,
    "ind_updates_per_episode": 5,
    "pop_updates_per_episode": 5,
    "search_random_steps": 3,
    "search_bo_steps": 2,
    "surrogate_states": 4,
    "eval_episodes": 1,
    "probe_designs": 2,  # held-out designs tried zero-shot: on the grid too
}


@pytest.mark.parametrize("method", ["c2_rf", "c2"])
def test_a_co_design_run_records_valid_designs_that_replay(method: str, tmp_path, capsys) -> None:
    import json

    from c2bench.cli import main as c2_main

    out = tmp_path / "run"
    argv = ["run", "--env", "C2HalfCheetahMixed-v0", "--method", method, "--profile", "smoke"]
    argv += ["--seed", "0", "--out", str(out), "--no-progress"]
    for key, value in TINY.items():
        argv += ["--override", f"{key}={json.dumps(value)}"]
    assert c2_main(argv) == 0
    env = make("C2HalfCheetahMixed-v0")
    space = env.unwrapped.morph_space
    rows = [json.loads(line) for line in (out / "designs.jsonl").read_text().splitlines()]
    assert len(rows) == 4 and {r["source"] for r in rows} >= {"initial", "optimized"}
    for row in rows:
        design = [row["morph"][name] for name in env.unwrapped.morph_names]
        assert space.contains(np.array(design)), design
    capsys.readouterr()
    assert c2_main(["eval", str(out), "--design", "3"]) == 0
    replay = capsys.readouterr().out
    assert f"return {rows[3]['eval_return']:.4f}" in replay


def test_the_minari_export_records_each_mixed_design_exactly(tmp_path, capsys, monkeypatch):
    """The dataset of a mixed-space run: every episode's design, stepped lengths and motor
    indices, exactly as recorded (on the grid, also in the observations), the catalogue in
    the description, and recover_environment builds an episode's motors."""
    import json

    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    from c2bench.cli import main as c2_main

    out = tmp_path / "run"
    argv = ["run", "--env", "C2HalfCheetahMixed-v0", "--method", "c2_rounded", "--profile"]
    argv += ["smoke", "--seed", "0", "--out", str(out), "--no-progress"]
    for key, value in {**TINY, "design_iterations": 3, "probe_designs": 0}.items():
        argv += ["--override", f"{key}={json.dumps(value)}"]
    assert c2_main(argv) == 0
    assert c2_main(["export-dataset", str(out), str(tmp_path / "datasets")]) == 0
    capsys.readouterr()
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    dataset = minari.load_dataset("c2/C2HalfCheetahMixed-c2_rounded-seed0-v0")
    description = dataset.storage.metadata["description"]
    assert "back_thigh_motor: 0 (light), 1 (stock), 2 (strong)" in description
    u = make("C2HalfCheetahMixed-v0").unwrapped
    rows = [json.loads(line) for line in (out / "designs.jsonl").read_text().splitlines()]
    designs = {r["iteration"]: [r["morph"][n] for n in u.morph_names] for r in rows}
    assert any(d[6:] != [1.0] * 6 for d in designs.values())  # a catalogue choice is searched
    episodes = list(dataset.iterate_episodes())
    assert {int(e.infos["iteration"][0]) for e in episodes} == set(designs)
    for episode in episodes:
        design = designs[int(episode.infos["iteration"][0])]
        assert (episode.infos["morph"] == design).all()
        assert (episode.observations[:, -12:] == design).all()  # exact: on the grid
        assert u.morph_space.contains(episode.observations[0, -12:])
    last = episodes[-1]
    env = dataset.recover_environment(morph=last.infos["morph"][0])
    env.reset(seed=0)
    gear = env.unwrapped.model.actuator_gear[:, 0]
    stock = [120.0, 90.0, 60.0, 120.0, 60.0, 30.0]
    motors = [MOTORS[int(i)]["gear"] for i in last.infos["morph"][0][6:]]
    assert gear == pytest.approx([g * m for g, m in zip(stock, motors, strict=True)])
    env.close()
