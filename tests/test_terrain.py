"""The ground arguments (c2envs.terrain): floor friction, slope and rough terrain, applied to
the MuJoCo envs and the PyBullet quadruped, seeded, checked, and harmless at their defaults."""

from __future__ import annotations

import copy
import json
import pickle
import shutil
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import c2envs  # noqa: F401  (registers the ids)
from c2bench.cli import main as c2_main
from c2bench.leaderboard.aggregate import build_report
from c2bench.leaderboard.retrain import RETRAIN_JSON, reference_file, retrain_file
from c2envs.mujoco_base import _rest_clearance
from c2envs.terrain import MUJOCO_GRID, QUADRUPED_GRID, check_ground, tilted_gravity

CHEETAH = "C2HalfCheetah-v0"
QUAD = "C2Quadruped-v0"


def _make(env_id: str, **kwargs):
    return gym.make(env_id, **kwargs).unwrapped


def _floor(model: mujoco.MjModel) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")


def _quad_ground(env, grid=QUADRUPED_GRID) -> np.ndarray:
    """The quadruped's ground heights under a few grid points, read by ray casts."""
    bc = env._bullet
    points = [(1, 1), (3, 7), (10, 50), (35, 150), (5, 100)]  # (row, col), not under the robot
    heights = []
    for row, col in points:
        x, y = grid.x_range[0] + col * grid.cell, grid.y_range[0] + row * grid.cell
        hit = bc.rayTest([x, y, 1.0], [x, y, -1.0])[0]
        heights.append(hit[3][2])
    return np.array(heights)


# ------------------------------------------------------------------ defaults and checks
@pytest.mark.parametrize("env_id", ["C2HalfCheetah-v0", "C2Ant-v0", "C2Hopper-v0"])
def test_default_ground_is_the_stock_model(env_id):
    stock, same = _make(env_id), _make(env_id, floor_friction=None, slope=0.0, terrain="flat")
    for env in (stock, same):
        assert env.model.nhfield == 0
    assert np.array_equal(stock.model.opt.gravity, [0.0, 0.0, -9.81])
    assert np.array_equal(same.model.geom_friction, stock.model.geom_friction)
    assert np.array_equal(same.model.geom_priority, stock.model.geom_priority)
    assert np.array_equal(same.model.body_pos, stock.model.body_pos)
    # Defaults are not passed on as pickling arguments (the EzPickle kwargs stay as before).
    assert "terrain" not in stock._ezpickle_kwargs


GROUND_IDS = [e for e in c2envs.ENV_IDS if e != "C2Swimmer-v0"]


def test_the_swimmer_refuses_ground_arguments():
    # It never touches its floor (contype 0): friction, terrain and slope would do nothing.
    for kwargs in ({"terrain": "rough"}, {"floor_friction": 0.5}, {"slope": 5.0}):
        with pytest.raises(ValueError, match="never touches its floor"):
            gym.make("C2Swimmer-v0", **kwargs)
    assert _make("C2Swimmer-v0", terrain="flat", slope=0.0).model.nhfield == 0


@pytest.mark.parametrize("env_id", GROUND_IDS)
@pytest.mark.parametrize(
    ("name", "value", "allowed"),
    [
        ("floor_friction", -0.1, "[0, 10]"),
        ("floor_friction", 11.0, "[0, 10]"),
        ("floor_friction", float("nan"), "[0, 10]"),
        ("floor_friction", "low", "[0, 10]"),
        ("slope", 46.0, "[-45, 45]"),
        ("slope", float("inf"), "[-45, 45]"),
        ("slope", True, "[-45, 45]"),
        ("terrain", "hills", "['flat', 'rough']"),
        ("terrain", None, "['flat', 'rough']"),
        ("terrain_height", 0.0, "(0, 1]"),
        ("terrain_height", 2.0, "(0, 1]"),
        ("terrain_seed", -1, "[0, 2**32 - 1]"),
        ("terrain_seed", 2**32, "[0, 2**32 - 1]"),
        ("terrain_seed", 1.5, "[0, 2**32 - 1]"),
    ],
)
def test_bad_ground_arguments_are_refused_in_one_line(env_id, name, value, allowed):
    with pytest.raises(ValueError) as info:
        gym.make(env_id, **{name: value})
    message = str(info.value)
    assert message.startswith(f"{name} = ") and allowed in message and "\n" not in message


def test_check_ground_accepts_the_range_ends():
    ground = check_ground(floor_friction=0, slope=-45, terrain="rough", terrain_height=1)
    assert (ground.floor_friction, ground.slope, ground.terrain_height) == (0.0, -45.0, 1.0)
    assert check_ground(terrain_seed=2**32 - 1).terrain_seed == 2**32 - 1


def test_tilted_gravity_points_down_the_slope():
    g = tilted_gravity((0.0, 0.0, -9.81), 30.0)
    assert g == pytest.approx([-9.81 * 0.5, 0.0, -9.81 * np.sqrt(3) / 2])
    assert np.linalg.norm(g) == pytest.approx(9.81)


# ------------------------------------------------------------------ seeding
def test_mujoco_terrain_is_fixed_by_its_seed():
    env = _make(CHEETAH, terrain="rough", terrain_seed=3)
    first = env.model.hfield_data.copy()
    env.reset(seed=0)
    env.reset(seed=0)
    assert np.array_equal(env.model.hfield_data, first)  # two resets, one seed
    env.reset(seed=123)
    assert np.array_equal(env.model.hfield_data, first)  # the reset's seed is not the ground's
    env.reset(options={"morph": [1.4] * 6})  # a new design: a new model, the same ground
    assert np.array_equal(env.model.hfield_data, first)
    assert np.array_equal(_make(CHEETAH, terrain="rough", terrain_seed=3).model.hfield_data, first)
    other = _make(CHEETAH, terrain="rough", terrain_seed=4).model.hfield_data
    assert other.shape == first.shape and np.abs(other - first).mean() > 0.1
    assert first.shape == (MUJOCO_GRID.nrow * MUJOCO_GRID.ncol,)


def test_quadruped_terrain_is_fixed_by_its_seed():
    env = _make(QUAD, terrain="rough", terrain_seed=3)
    env.reset(seed=0)
    first = _quad_ground(env)
    assert first.max() > 0.002  # a ray finds the bumps, not the flat floor
    env.reset(seed=0)
    assert np.array_equal(_quad_ground(env), first)
    env.reset(seed=99, options={"morph": [1.3] * 6})  # another seed and design: a rebuild
    assert np.array_equal(_quad_ground(env), first)
    assert np.array_equal(_quad_ground(_make(QUAD, terrain="rough", terrain_seed=3)), first)
    other = _quad_ground(_make(QUAD, terrain="rough", terrain_seed=4))
    assert not np.allclose(other, first)
    # The rays see the heights the env drew (PyBullet's rows run along x).
    heights = env._ground_heights
    assert first[1] == pytest.approx(heights[3, 7], abs=1e-6)
    assert first[3] == pytest.approx(heights[35, 150], abs=1e-6)


# ------------------------------------------------------------------ friction
def _cheetah_slide(**kwargs) -> float:
    """How far the HalfCheetah slides from 3 m/s forward with no torque in 0.5 s."""
    env = _make(CHEETAH, reset_noise_scale=0.0, **kwargs)
    env.reset(seed=0)
    for _ in range(10):  # settle onto the floor
        env.step(np.zeros(6))
    env.data.qvel[0] = 3.0
    x0 = env.data.qpos[0]
    for _ in range(10):
        env.step(np.zeros(6))
    return float(env.data.qpos[0] - x0)


def test_floor_friction_is_the_floors_and_decides_contacts():
    env = _make(CHEETAH, floor_friction=0.05)
    floor = _floor(env.model)
    assert env.model.geom_friction[floor, 0] == 0.05
    assert env.model.geom_priority[floor] == 1
    # The robot's geoms have friction 0.4: without the floor's priority MuJoCo would take the
    # maximum, and a slippery floor would change nothing.
    stock, ice, glue = (
        _cheetah_slide(),
        _cheetah_slide(floor_friction=0.05),
        _cheetah_slide(floor_friction=2.0),
    )
    assert ice > stock + 0.2 and stock > glue


def test_quadruped_floor_friction():
    def slide(**kwargs) -> float:
        env = _make(QUAD, reset_noise_scale=0.0, **kwargs)
        env.reset(seed=0)
        bc = env._bullet
        for _ in range(50):
            bc.stepSimulation()
        bc.resetBaseVelocity(env._robot, [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        x0 = bc.getBasePositionAndOrientation(env._robot)[0][0]
        for _ in range(100):
            bc.stepSimulation()
        return bc.getBasePositionAndOrientation(env._robot)[0][0] - x0

    env = _make(QUAD, floor_friction=0.1)
    assert env._bullet.getDynamicsInfo(env._floor, -1)[1] == pytest.approx(0.1)
    assert slide(floor_friction=0.05) > slide() + 0.02


# ------------------------------------------------------------------ slope
def test_mujoco_slope_makes_a_passive_robot_drift_downhill():
    def drift(slope: float) -> float:
        env = _make(CHEETAH, slope=slope, reset_noise_scale=0.0)
        env.reset(seed=0)
        for _ in range(40):
            env.step(np.zeros(6))
        return float(env.data.qpos[0])

    env = _make(CHEETAH, slope=30.0)
    assert env.model.opt.gravity == pytest.approx(tilted_gravity((0, 0, -9.81), 30.0))
    up, flat, down = drift(30.0), drift(0.0), drift(-30.0)
    assert abs(flat) < 0.1
    assert up < -0.3 and down > 0.3  # > 0: uphill in +x, so the robot slides back


def test_quadruped_slope_makes_it_drift_downhill():
    def drift(slope: float) -> float:
        env = _make(QUAD, slope=slope, reset_noise_scale=0.0)
        env.reset(seed=0)
        for _ in range(100):
            obs, *_ = env.step(np.zeros(4))  # the CPG's zero-action gait
        return float(obs[0])

    up, flat, down = drift(30.0), drift(0.0), drift(-30.0)
    assert up < flat - 0.3 and down > flat + 0.3


# ------------------------------------------------------------------ heightfield
@pytest.mark.parametrize("env_id", [e for e in GROUND_IDS if e != QUAD])
def test_rough_terrain_is_in_the_model_and_the_robot_starts_above_it(env_id):
    flat = _make(env_id, reset_noise_scale=0.0)
    env = _make(env_id, terrain="rough", terrain_height=0.08, reset_noise_scale=0.0)
    model = env.model
    assert model.nhfield == 1
    assert model.hfield_size[0, 2] == 0.08 and model.hfield_data.max() == 1.0
    assert model.hfield_data.min() == 0.0
    env.reset(seed=0)
    flat.reset(seed=0)
    # Lowest point: as high above the highest bump as on flat ground above the floor.
    lowest, lowest_flat = _rest_clearance(model, env.data), _rest_clearance(flat.model, flat.data)
    assert lowest == pytest.approx(lowest_flat + 0.08, abs=1e-9) and lowest > 0.08
    # The robot lands on the heightfield: it collides.
    hfield = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "c2_terrain")
    touched = False
    for _ in range(40):
        env.step(np.zeros(env.action_space.shape))
        geoms = env.data.contact.geom[: env.data.ncon]
        touched |= bool((geoms == hfield).any())
    assert touched


def test_quadruped_rough_terrain_spawn_and_contact():
    flat = _make(QUAD)
    env = _make(QUAD, terrain="rough", terrain_height=0.02)
    assert env._spawn_z == pytest.approx(flat._spawn_z + 0.02)
    assert env._ground_heights.max() == pytest.approx(0.02)
    env.reset(seed=0)
    bc = env._bullet
    terrain = [b for b in range(bc.getNumBodies()) if b not in (env._floor, env._robot)]
    assert len(terrain) == 1
    touched = False
    for _ in range(60):
        env.step(np.zeros(4))
        touched |= len(bc.getContactPoints(env._robot, terrain[0])) > 0
    assert touched


# ------------------------------------------------------------------ the env contract
@pytest.mark.parametrize("env_id", [CHEETAH, QUAD])
def test_env_checker_and_pickling_with_ground_arguments(env_id):
    kwargs = {"terrain": "rough", "terrain_seed": 5, "slope": 5.0, "floor_friction": 0.7}
    env = gym.make(env_id, **kwargs)
    check_env(env.unwrapped, skip_render_check=True)
    for clone in (pickle.loads(pickle.dumps(env.unwrapped)), copy.deepcopy(env.unwrapped)):
        assert clone.ground == env.unwrapped.ground
        assert np.array_equal(clone._ground_heights, env.unwrapped._ground_heights)


def test_exported_design_keeps_the_ground(tmp_path):
    env = _make(CHEETAH, terrain="rough", floor_friction=0.3, slope=10.0)
    path = env.export_design(tmp_path / "cheetah.xml")["path"]
    model = mujoco.MjModel.from_xml_path(path)
    assert np.array_equal(model.hfield_data, env.model.hfield_data)
    assert np.allclose(model.opt.gravity, env.model.opt.gravity)
    assert model.geom_friction[_floor(model), 0] == 0.3


# ------------------------------------------------------------------ the application
TINY_RUN = {
    "episode_length": 30,
    "design_iterations": 2,
    "n_initial_designs": 1,
    "initial_episodes": 1,
    "episodes_per_design": 1,
    "net_arch": [16, 16],
    "batch_size": 16,
    "ind_updates_per_episode": 5,
    "pop_updates_per_episode": 5,
    "search_random_steps": 3,
    "search_bo_steps": 1,
    "surrogate_states": 4,
    "eval_episodes": 1,
}
TINY_RETRAIN = {
    "episode_length": 30,
    "initial_episodes": 1,
    "ind_updates_per_episode": 5,
    "batch_size": 16,
    "net_arch": [16, 16],
    "eval_episodes": 1,
}


def _flags(values: dict) -> list[str]:
    return [f"--override={k}={json.dumps(v)}" for k, v in values.items()]


@pytest.fixture(scope="module")
def two_grounds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two tiny c2 runs of C2HalfCheetah-v0, seed 0 on flat and seed 1 on rough ground."""
    root = tmp_path_factory.mktemp("grounds") / "sweep"
    for name, seed, ground in (("flat", 0, []), ("rough", 1, ["--env-kwargs", "terrain=rough"])):
        argv = ["run", "--env", CHEETAH, "--profile", "smoke", "--seed", str(seed)]
        argv += ["--out", str(root / name)]
        assert c2_main([*argv, "--no-progress", *ground, *_flags(TINY_RUN)]) == 0
    return root


def test_cli_records_the_ground_and_the_leaderboard_keeps_grounds_apart(two_grounds):
    config = json.loads((two_grounds / "rough" / "config.json").read_text())
    assert config["env_kwargs"] == {"terrain": "rough"}
    assert json.loads((two_grounds / "flat" / "config.json").read_text())["env_kwargs"] == {}
    report = build_report(two_grounds)
    tables = {t.title: t for t in report.tables}
    assert set(tables) == {f"{CHEETAH} (default env)", f"{CHEETAH} (terrain=rough)"}
    rough = tables[f"{CHEETAH} (terrain=rough)"]
    assert [r.run_dir.name for r in rough.runs] == ["rough"]  # one seed each: never pooled
    assert rough.slug.endswith("_terrain-rough") and rough.variant == ""
    assert len({t.slug for t in report.tables}) == 2


def test_retrain_on_another_ground_writes_beside_the_own_files(two_grounds, tmp_path):
    root = tmp_path / "sweep"
    shutil.copytree(two_grounds, root)
    argv = ["bench", "retrain", str(root), "--random-designs", "0", *_flags(TINY_RETRAIN)]
    assert c2_main([*argv, "--env-kwargs", "terrain=rough"]) == 0
    for name in ("flat", "rough"):
        assert not (root / name / RETRAIN_JSON).exists()  # the report's own-ground file
        (entry,) = json.loads(retrain_file(root / name, {"terrain": "rough"}).read_text())[
            "entries"
        ]
        assert entry["schedule"]["env_kwargs"] == {"terrain": "rough"}
    assert retrain_file(root / "flat", {"terrain": "rough"}).name == "retrain_on_terrain-rough.json"
    refs = reference_file(root, CHEETAH, {"terrain": "rough"})
    assert refs.name == f"retrain_references_{CHEETAH}_on_terrain-rough.json" and refs.is_file()
    assert not reference_file(root, CHEETAH).exists()
    assert all(t.retrain is None for t in build_report(root).tables)  # not mixed into the report


def test_the_report_cross_evaluates_each_grounds_designs_on_both_grounds(two_grounds, tmp_path):
    """Own ground, all on rough, all on flat: the report's table per robot holds each run's
    chosen design on each ground and the references on each, as the retrain files say."""
    from c2bench.leaderboard.report import write_report

    root = tmp_path / "sweep"
    shutil.copytree(two_grounds, root)
    argv = ["bench", "retrain", str(root), "--random-designs", "1", *_flags(TINY_RETRAIN)]
    assert c2_main(argv) == 0  # each on its own ground (retrain.json)
    for ground in ("terrain=rough", "terrain=flat"):
        assert c2_main([*argv, "--env-kwargs", ground]) == 0
    report = build_report(root)
    (part,) = report.cross_ground
    assert (part.env_id, part.task, part.grounds) == (CHEETAH, "", ["flat", "terrain=rough"])
    flat_row, rough_row = "c2, designed on flat", "c2, designed on terrain=rough"
    assert part.designed_on == {flat_row: "flat", rough_row: "terrain=rough"}

    def entry(run: str, ground: dict | None) -> float:
        (e,) = json.loads(retrain_file(root / run, ground).read_text())["entries"]
        return e["eval_return"]

    # Each run's own ground from retrain.json, the other from retrain_on_*.json (seed 0 flat,
    # seed 1 rough): terrain=flat is the flat ground, whatever the arguments say it with.
    assert part.returns[flat_row] == {
        "flat": {0: entry("flat", None)},
        "terrain=rough": {0: entry("flat", {"terrain": "rough"})},
    }
    assert part.returns[rough_row] == {
        "flat": {1: entry("rough", {"terrain": "flat"})},
        "terrain=rough": {1: entry("rough", None)},
    }
    # The flat references come from retrain_references_ENV.json (env_kwargs {}) and from
    # ..._on_terrain-flat.json ({"terrain": "flat"}): one ground, counted once.
    refs = json.loads(reference_file(root, CHEETAH).read_text())["entries"]
    flat_default = [e for e in refs if e["design"] == "default" and not e["schedule"]["env_kwargs"]]
    assert part.default["flat"] == [flat_default[0]["eval_return"]]
    assert len(part.default["terrain=rough"]) == 1 and len(part.random["flat"]) == 1
    # On each ground, the designs made for it against those made for the other.
    own = {(g, a, b): p.point for g, a, b, p in part.own_vs_other}
    mine, theirs = entry("flat", None), entry("rough", {"terrain": "flat"})
    assert own[("flat", flat_row, rough_row)] == (mine > theirs) + 0.5 * (mine == theirs)
    assert set(own) == {("flat", flat_row, rough_row), ("terrain=rough", rough_row, flat_row)}
    write_report(root, plots=False)
    text = (root / "LEADERBOARD.md").read_text()
    assert f"## Designs for terrain: {CHEETAH}, retrained on each ground" in text
    assert "| Designs | on flat | on terrain=rough |" in text
    assert f"| {flat_row} | {entry('flat', None):.1f} (1) |" in text
    saved = json.loads((root / "results.json").read_text())["cross_ground"]
    assert saved[0]["grounds"] == ["flat", "terrain=rough"]


def test_no_cross_ground_table_without_another_grounds_retrain(two_grounds, tmp_path):
    root = tmp_path / "sweep"
    shutil.copytree(two_grounds, root)
    argv = ["bench", "retrain", str(root), "--random-designs", "0", *_flags(TINY_RETRAIN)]
    assert c2_main(argv) == 0  # own ground only: each run's chosen design on one ground
    assert build_report(root).cross_ground == []
