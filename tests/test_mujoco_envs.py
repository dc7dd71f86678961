"""C2HalfCheetah-v0 and C2Ant-v0: design space, stock equivalence, geometry, export, rendering.

The contract points every MuJoCo env shares (observation structure, mass models, inf/NaN
actions, the tracking camera) are tested here for all of them.
"""

import copy
import gc
import os

# Headless rendering: MuJoCo's EGL backend (Mesa's software renderer without a GPU).
os.environ.setdefault("MUJOCO_GL", "egl")

import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import c2envs

REPO = Path(__file__).resolve().parents[1]
STOCK = {"C2HalfCheetah-v0": "HalfCheetah-v5", "C2Ant-v0": "Ant-v5"}
IDS = list(STOCK)
N_PARAMS = {
    "C2HalfCheetah-v0": 6,
    "C2Ant-v0": 8,
    "C2Hopper-v0": 3,
    "C2Walker2d-v0": 6,
    "C2Swimmer-v0": 3,
    "C2Humanoid-v0": 4,
}
ALL_STOCK = {
    **STOCK,
    "C2Hopper-v0": "Hopper-v5",
    "C2Walker2d-v0": "Walker2d-v5",
    "C2Swimmer-v0": "Swimmer-v5",
    "C2Humanoid-v0": "Humanoid-v5",
}
ALL_IDS = list(ALL_STOCK)
STOCK_TORSO_Z = {
    "C2HalfCheetah-v0": 0.7,
    "C2Ant-v0": 0.75,
    "C2Hopper-v0": 1.25,
    "C2Walker2d-v0": 1.25,
    "C2Swimmer-v0": 0.0,
    "C2Humanoid-v0": 1.4,
}


def torso_height(env: gym.Env) -> float:
    """Initial torso height: in Ant's free joint, in HalfCheetah's torso body position."""
    u = env.unwrapped
    return u.init_qpos[2] if u.spec.id == "C2Ant-v0" else u.model.body_pos[1, 2]


pytestmark = pytest.mark.usefixtures("in_tmp_dir")  # MuJoCo writes MUJOCO_LOG.TXT


def make_stock(env_id: str, **kwargs) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # settotalmass is deprecated
        return gym.make(ALL_STOCK[env_id], **kwargs)


def random_design(env_id: str, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.5, 1.5, N_PARAMS[env_id])


def array_fields(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {
        name: getattr(model, name)
        for name in dir(model)
        if not name.startswith("_") and isinstance(getattr(model, name, None), np.ndarray)
    }


def segment_ids(env: gym.Env) -> tuple[np.ndarray, np.ndarray]:
    """Compiled (capsule geom, moved child body or -1) ids of each design parameter."""
    u = env.unwrapped
    geoms = u.segment_geoms()
    entries = {e.name: e for e in u.morph_spec.entries}
    children = []
    for name in u.morph_names:
        entry = entries[name]
        if entry.bodies:
            children.append(u.model.body(entry.bodies[0]).id)
        elif entry.joints:
            children.append(u.model.jnt_bodyid[u.model.joint(entry.joints[0]).id])
        else:
            children.append(-1)
    return np.array([geoms[name] for name in u.morph_names]), np.array(children)


def capsule_ends(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """The two end-cap centres of a capsule in its body's frame."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[geom])
    half = rot.reshape(3, 3)[:, 2] * model.geom_size[geom, 1]
    return np.array([model.geom_pos[geom] - half, model.geom_pos[geom] + half])


def capsule_volume(radius: np.ndarray, half_length: np.ndarray) -> np.ndarray:
    return np.pi * radius**2 * 2 * half_length + 4 / 3 * np.pi * radius**3


def lowest_point_at_rest(model: mujoco.MjModel) -> float:
    """Lowest point of the robot with qpos0 and every limited hinge moved into its range."""
    data = mujoco.MjData(model)  # qpos = qpos0
    for j in range(model.njnt):
        if model.jnt_limited[j] and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            adr = model.jnt_qposadr[j]
            data.qpos[adr] = np.clip(model.qpos0[adr], *model.jnt_range[j])
    mujoco.mj_kinematics(model, data)
    lows = []
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0:
            continue
        axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * model.geom_size[g, 1]
        ends_z = data.geom_xpos[g, 2] + np.array([axis[2], -axis[2]])
        lows.append(ends_z.min() - model.geom_size[g, 0])
    return min(lows)


# ---------------------------------------------------------------------------- contract
def test_registration_and_import_free_make():
    assert set(IDS) <= set(c2envs.ENV_IDS)
    for env_id in IDS:
        assert gym.spec(env_id).max_episode_steps == 1000
    code = "import gymnasium; e = gymnasium.make('c2envs:C2Ant-v0'); print(e.unwrapped.morph)"
    env = {**os.environ, "PYTHONPATH": str(REPO)}  # a fresh interpreter, in tmp_path
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == str(np.ones(8))


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_design_space_and_observation(env_id):
    env = gym.make(env_id)
    u = env.unwrapped
    n = N_PARAMS[env_id]
    assert len(u.morph_names) == n and all(isinstance(s, str) for s in u.morph_names)
    assert np.array_equal(u.morph_space.low, np.full(n, 0.5))
    assert np.array_equal(u.morph_space.high, np.full(n, 1.5))
    assert np.array_equal(u.default_morph, np.ones(n))
    u.morph[0] = 1.3  # a copy: the env is untouched
    assert np.array_equal(u.morph, np.ones(n))

    m = random_design(env_id)
    obs, _ = env.reset(seed=0, options={"morph": m})
    assert np.array_equal(obs[-n:], m) and np.array_equal(u.morph, m)
    assert obs in env.observation_space
    assert np.array_equal(env.observation_space.low[-n:], u.morph_space.low)
    assert np.array_equal(env.observation_space.high[-n:], u.morph_space.high)
    structure = u.observation_structure
    assert list(structure)[-1] == "morph" and structure["morph"] == n
    obs, *_ = env.step(env.action_space.sample())
    assert np.array_equal(obs[-n:], m)

    # A partial dict changes only the named parameters.
    name = u.morph_names[1]
    obs, _ = env.reset(options={"morph": {name: 0.7}})
    expected = m.copy()
    expected[1] = 0.7
    assert np.array_equal(u.morph, expected) and np.array_equal(obs[-n:], expected)


@pytest.mark.parametrize("env_id", ALL_IDS)
@pytest.mark.parametrize("design", ["default", "random"])
def test_env_checkers(env_id, design):
    morph = None if design == "default" else random_design(env_id, seed=1)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity")  # as the v5 envs
        warnings.filterwarnings("ignore", message=".*symmetric and normalized")  # Humanoid
        # With the render check (each of the env's render modes; headless, they leave out
        # "human", see c2envs.rendering).
        check_env(gym.make(env_id, morph=morph, render_mode="rgb_array").unwrapped)
        sb3_check_env(gym.make(env_id, morph=morph).unwrapped)


# ---------------------------------------------------------------------------- stock
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_default_design_is_the_stock_model(env_id):
    env, stock = gym.make(env_id), make_stock(env_id)
    ours, theirs = array_fields(env.unwrapped.model), array_fields(stock.unwrapped.model)
    assert ours.keys() == theirs.keys()
    for name, value in theirs.items():
        assert np.array_equal(ours[name], value), name  # masses, geometry, everything

    n_phys = stock.observation_space.shape[0]
    obs, info = env.reset(seed=7)
    obs_s, info_s = stock.reset(seed=7)
    assert np.array_equal(obs[:n_phys], obs_s) and info.keys() == info_s.keys()
    stock.action_space.seed(7)
    for _ in range(300):
        action = stock.action_space.sample()
        obs, rew, term, trunc, info = env.step(action)
        obs_s, rew_s, term_s, trunc_s, info_s = stock.step(action)
        assert np.array_equal(obs[:n_phys], obs_s) and rew == rew_s
        assert (term, trunc) == (term_s, trunc_s)
        assert all(np.array_equal(info[k], v) for k, v in info_s.items())  # arrays too
        if term or trunc:
            env.reset(seed=1)
            stock.reset(seed=1)


def test_constructor_args_pass_through():
    env = gym.make("C2Ant-v0", include_cfrc_ext_in_observation=False, ctrl_cost_weight=0.0)
    assert env.observation_space.shape == (27 + 8,)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(8, dtype=np.float32))
    assert info["reward_ctrl"] == 0.0
    env = gym.make("C2HalfCheetah-v0", exclude_current_positions_from_observation=False)
    assert env.observation_space.shape == (18 + 6,)
    assert env.unwrapped.observation_structure == {"qpos": 9, "qvel": 9, "morph": 6}


# ---------------------------------------------------------------------------- geometry
@pytest.mark.parametrize("env_id", IDS)
def test_segments_scale_and_stay_attached(env_id):
    m = random_design(env_id, seed=2)
    env = gym.make(env_id, morph=m)
    stock = gym.make(env_id)
    model, ref = env.unwrapped.model, stock.unwrapped.model
    geoms, children = segment_ids(env)
    for f, g, child in zip(m, geoms, children, strict=True):
        np.testing.assert_allclose(model.geom_size[g], ref.geom_size[g] * [1, f, 1], rtol=1e-12)
        np.testing.assert_allclose(model.geom_pos[g], ref.geom_pos[g] * f, atol=1e-15)
        np.testing.assert_allclose(model.geom_quat[g], ref.geom_quat[g], atol=1e-15)
        if child < 0:
            continue
        np.testing.assert_allclose(model.body_pos[child], ref.body_pos[child] * f, atol=1e-15)
        # The capsule's far end keeps its place relative to the joint of the next segment
        # (for the Ant it is that joint exactly).
        far = np.argmax(np.linalg.norm(capsule_ends(ref, g), axis=1))
        gap = capsule_ends(model, g)[far] - model.body_pos[child]
        ref_gap = capsule_ends(ref, g)[far] - ref.body_pos[child]
        np.testing.assert_allclose(gap, ref_gap * f, atol=1e-12)
        if env_id == "C2Ant-v0":
            np.testing.assert_allclose(gap, 0.0, atol=1e-12)
    # Everything else is untouched.
    others = np.setdiff1d(np.arange(ref.ngeom), geoms)
    assert np.array_equal(model.geom_size[others], ref.geom_size[others])


@pytest.mark.parametrize("env_id", IDS)
def test_mass_follows_geometry_at_stock_density(env_id):
    m = random_design(env_id, seed=3)
    model = gym.make(env_id, morph=m).unwrapped.model
    ref = gym.make(env_id).unwrapped.model
    geoms, _ = segment_ids(gym.make(env_id))
    bodies = ref.geom_bodyid[geoms]
    radius = ref.geom_size[geoms, 0]
    density = ref.body_mass[bodies] / capsule_volume(radius, ref.geom_size[geoms, 1])
    expected = density * capsule_volume(radius, ref.geom_size[geoms, 1] * m)
    np.testing.assert_allclose(model.body_mass[bodies], expected, rtol=1e-12)
    assert np.all(np.sign(model.body_mass[bodies] - ref.body_mass[bodies]) == np.sign(m - 1))
    assert model.body_mass[1] == pytest.approx(ref.body_mass[1], rel=1e-14)  # torso
    # HalfCheetah's settotalmass="14" applies to the stock geometry only.
    assert not np.isclose(model.body_mass.sum(), ref.body_mass.sum())


@pytest.mark.parametrize("env_id", IDS)
def test_feet_move_with_the_legs(env_id):
    def foot_tips(env):
        u = env.unwrapped
        data = mujoco.MjData(u.model)
        mujoco.mj_kinematics(u.model, data)
        geoms, children = segment_ids(env)
        tips = []
        for g in geoms[children < 0]:
            axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * u.model.geom_size[g, 1]
            ends = data.geom_xpos[g] + np.array([axis, -axis])
            tips.append(ends[np.argmax(np.linalg.norm(ends - data.xpos[1], axis=1))])
        return np.linalg.norm(np.array(tips) - data.xpos[1], axis=1)

    n = N_PARAMS[env_id]
    stock = foot_tips(gym.make(env_id))
    assert np.all(foot_tips(gym.make(env_id, morph=np.full(n, 1.5))) > stock + 0.05)
    assert np.all(foot_tips(gym.make(env_id, morph=np.full(n, 0.5))) < stock - 0.05)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_initial_height_keeps_the_stock_clearance(env_id):
    n = N_PARAMS[env_id]
    stock = gym.make(env_id)
    assert torso_height(stock) == STOCK_TORSO_Z[env_id]
    clearance = lowest_point_at_rest(stock.unwrapped.model)
    for m in (np.full(n, 0.5), np.full(n, 1.5), np.resize([0.5, 1.5], n), random_design(env_id)):
        env = gym.make(env_id, morph=m)
        assert lowest_point_at_rest(env.unwrapped.model) == pytest.approx(clearance, abs=1e-12)
        if env_id == "C2Swimmer-v0":  # it lies in the plane of its joints: no design lifts it
            assert torso_height(env) == pytest.approx(0.0, abs=1e-12)
        else:
            assert torso_height(env) != STOCK_TORSO_Z[env_id]


def test_ant_healthy_range_follows_the_initial_height():
    env = gym.make("C2Ant-v0")
    u = env.unwrapped
    assert u.healthy_z_range == (0.2, 1.0)
    for m in (np.full(8, 1.5), np.full(8, 0.5)):
        env.reset(seed=0, options={"morph": m})
        lift = u.init_qpos[2] - 0.75
        assert u.healthy_z_range == pytest.approx((0.2, 1.0 + lift), abs=1e-12)
        # Never unhealthy right after a reset, even with the largest noise.
        assert u.init_qpos[2] + 0.1 < u.healthy_z_range[1] - 0.1
    env.reset(options={"morph": np.ones(8)})
    assert u.healthy_z_range == (0.2, 1.0)
    custom = gym.make("C2Ant-v0", morph=np.full(8, 1.5), healthy_z_range=(0.1, 2.0)).unwrapped
    assert custom.healthy_z_range == pytest.approx((0.1, 2.0 + custom.init_qpos[2] - 0.75))


def test_tall_ant_is_not_terminated_for_standing():
    env = gym.make("C2Ant-v0", morph=np.full(8, 1.5), reset_noise_scale=0.0)
    env.reset(seed=0)
    for _ in range(100):
        _, _, terminated, truncated, _ = env.step(np.zeros(8, dtype=np.float32))
        assert not (terminated or truncated)
    z = env.unwrapped.data.qpos[2]
    assert z > 0.45  # standing on its long shins, well above the stock Ant's 0.38 m


# ---------------------------------------------------------------------------- validation
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_invalid_designs_raise_and_leave_the_env_usable(env_id):
    n = N_PARAMS[env_id]
    name = gym.make(env_id).unwrapped.morph_names[2]
    bad = {
        "length": (np.ones(n + 1), "length"),
        "unknown": ({"tail": 1.0}, "tail"),
        "nan": ({name: float("nan")}, name),
        "high": ({name: 1.6}, "1.6"),
        "low": (np.r_[np.ones(n - 1), 0.4], "0.4"),
    }
    for value, needle in bad.values():
        with pytest.raises(ValueError, match=needle):
            gym.make(env_id, morph=value)
    env = gym.make(env_id)
    m = random_design(env_id)
    env.reset(seed=0, options={"morph": m})
    model = env.unwrapped.model
    for value, needle in bad.values():
        with pytest.raises(ValueError, match=needle):
            env.reset(seed=0, options={"morph": value})
        assert np.array_equal(env.unwrapped.morph, m) and env.unwrapped.model is model
    with pytest.raises(ValueError, match=r"\[0\.5, 1\.5\]"):
        env.unwrapped.morph = {name: 1.6}
    obs, _ = env.reset(seed=0)
    assert np.array_equal(obs[-n:], m)
    obs, *_ = env.step(env.action_space.sample())
    assert np.isfinite(obs).all()

    clipped = gym.make(env_id, morph=np.r_[np.full(n - 1, 2.0), 0.1], clip_morph=True)
    assert np.array_equal(clipped.unwrapped.morph, np.r_[np.full(n - 1, 1.5), 0.5])


# ---------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize(
    "morph",
    [np.full(6, 0.5), np.full(6, 1.5), np.tile([0.5, 1.5], 3), np.tile([1.5, 0.5], 3)],
    ids=["small", "large", "short-long", "long-short"],
)
def test_extreme_half_cheetahs_stay_finite(morph):
    ends = random_steps_stay_finite("C2HalfCheetah-v0", morph, 1000)
    assert ends == [1000]  # never terminated: only the 1000-step time limit


@pytest.mark.parametrize("morph", [np.full(8, 0.5), np.full(8, 1.5), np.tile([1.5, 0.5], 4)])
def test_extreme_ants_stay_finite(morph):
    random_steps_stay_finite("C2Ant-v0", morph, 1000)


def random_steps_stay_finite(env_id: str, morph: np.ndarray, steps: int) -> list[int]:
    """Step ``steps`` seeded random actions (resetting at each episode end), asserting that
    every step is finite and no physics error; the step numbers at which episodes ended."""
    env = gym.make(env_id, morph=morph)
    env.reset(seed=0)
    env.action_space.seed(0)
    ends = []
    for step in range(1, steps + 1):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert "physics_error" not in info and np.isfinite(obs).all() and np.isfinite(reward)
        if terminated or truncated:
            ends.append(step)
            env.reset()
    return ends


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_same_seed_and_design_give_the_same_trajectory(env_id):
    m = random_design(env_id, seed=4)
    built = gym.make(env_id, morph=m)
    switched = gym.make(env_id)
    switched.reset(seed=1, options={"morph": random_design(env_id, seed=5)})
    trajectories = []
    for env, options in ((built, None), (switched, {"morph": m})):
        obs, _ = env.reset(seed=3, options=options)
        env.action_space.seed(3)
        steps = [obs]
        for _ in range(50):
            steps.append(env.step(env.action_space.sample())[0])
        trajectories.append(np.array(steps))
    assert np.array_equal(*trajectories)
    # Rebuilt from the pristine spec: no compounding after several design changes.
    for name, value in array_fields(built.unwrapped.model).items():
        assert np.array_equal(array_fields(switched.unwrapped.model)[name], value), name


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_design_persists_across_resets_and_copies(env_id):
    n = N_PARAMS[env_id]
    env = gym.make(env_id)
    m = random_design(env_id, seed=6)
    env.reset(seed=0, options={"morph": m})
    for options in (None, {}, {"morph": None}):
        obs, _ = env.reset(options=options)
        assert np.array_equal(obs[-n:], m)
    assert np.array_equal(copy.deepcopy(env.unwrapped).morph, m)


def test_vector_env_with_one_design_per_sub_env():
    designs = [np.full(6, 0.6), np.full(6, 1.4), random_design("C2HalfCheetah-v0")]
    envs = gym.vector.SyncVectorEnv(
        [lambda: gym.make("C2HalfCheetah-v0", max_episode_steps=5)] * len(designs)
    )
    envs.set_attr("morph", designs)
    obs, _ = envs.reset(seed=0)
    assert np.array_equal(obs[:, -6:], np.array(designs))
    for _ in range(12):  # through two autoresets
        obs, *_ = envs.step(envs.action_space.sample())
        assert np.array_equal(obs[:, -6:], np.array(designs))
    assert [tuple(m) for m in envs.get_attr("morph")] == [tuple(m) for m in designs]


# ---------------------------------------------------------------------------- failures
def test_physics_errors_truncate_without_raising():
    env = gym.make("C2HalfCheetah-v0")
    obs, _ = env.reset(seed=0)
    data = env.unwrapped.data
    data.qvel[0] = np.nan
    after, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert truncated and not terminated and reward == 0.0
    assert "BADQVEL" in info["physics_error"]
    assert np.array_equal(after, obs)  # the last valid observation

    env.reset(seed=0)
    env.unwrapped.data.qfrc_applied[:] = 1e30
    obs, _, _, truncated, info = env.step(np.zeros(6, dtype=np.float32))
    assert truncated and "BADQACC" in info["physics_error"] and np.isfinite(obs).all()
    env.unwrapped.data.qfrc_applied[:] = 0.0

    env.reset(seed=0)
    _, _, _, truncated, info = env.step(np.zeros(6, dtype=np.float32))
    assert not truncated and "physics_error" not in info


def test_physics_error_in_an_ant():
    env = gym.make("C2Ant-v0", morph=np.full(8, 1.5))
    env.reset(seed=0)
    env.unwrapped.data.qpos[3] = np.nan
    obs, reward, terminated, truncated, info = env.step(np.zeros(8, dtype=np.float32))
    assert truncated and not terminated and reward == 0.0 and np.isfinite(obs).all()
    assert "BADQPOS" in info["physics_error"]


# ---------------------------------------------------------------------------- export
@pytest.mark.parametrize("env_id", ALL_IDS)
@pytest.mark.parametrize("design", ["default", "random"])
def test_export_reproduces_geometry_and_masses(env_id, design, tmp_path):
    n = N_PARAMS[env_id]
    m = np.ones(n) if design == "default" else random_design(env_id, seed=8)
    env = gym.make(env_id, morph=m)
    model = env.unwrapped.model
    path = tmp_path / "robot.xml"
    report = env.unwrapped.export_design(path)
    loaded = mujoco.MjModel.from_xml_path(str(path))
    for name in ("geom_size", "geom_pos", "geom_quat", "body_pos", "body_quat", "qpos0"):
        np.testing.assert_allclose(getattr(loaded, name), getattr(model, name), atol=1e-12)
    for name in ("body_mass", "body_inertia"):
        np.testing.assert_allclose(getattr(loaded, name), getattr(model, name), rtol=1e-12)

    u = env.unwrapped
    assert report["morph"] == dict(zip(u.morph_names, m, strict=True))
    geoms, _ = segment_ids(env)
    stock_lengths = 2 * gym.make(env_id).unwrapped.model.geom_size[geoms, 1]
    np.testing.assert_allclose(list(report["segment_length_m"].values()), stock_lengths * m)
    assert list(report["segment_length_m"]) == list(u.morph_names)
    assert list(report["segment_mass_kg"].values()) == list(
        model.body_mass[model.geom_bodyid[geoms]]
    )
    assert list(report["body_mass_kg"].values()) == list(model.body_mass[1:])
    assert report["total_mass_kg"] == pytest.approx(model.body_mass.sum(), rel=1e-15)
    if env_id == "C2HalfCheetah-v0" and design == "default":
        assert report["total_mass_kg"] == pytest.approx(14.0, rel=1e-15)


# ---------------------------------------------------------------------------- rendering
def robot_pixels(frame: np.ndarray) -> np.ndarray:
    """Where the robot's tan (0.8, 0.6, 0.4) shows: neither the grey floor nor the blue sky."""
    rgb = frame.astype(int)
    return rgb[..., 0] - rgb[..., 2] > 40


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_frames_follow_the_design(env_id):
    gc.collect()  # free earlier tests' viewers before any context of this test exists
    n = N_PARAMS[env_id]
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=64)
    env.reset(seed=0)
    stock_frame = env.render()
    assert stock_frame.shape == (64, 64, 3) and stock_frame.std() > 10  # not blank
    env.reset(seed=0, options={"morph": np.full(n, 1.5)})
    long_frame = env.render()
    assert np.abs(long_frame.astype(int) - stock_frame).mean() > 1

    # The re-pointed renderer draws what a renderer built for this design draws (the
    # tracking camera looks at the same point of both).
    fresh = gym.make(env_id, render_mode="rgb_array", width=64, height=64, morph=np.full(n, 1.5))
    fresh.reset(seed=0)
    assert np.array_equal(fresh.render(), long_frame)
    assert np.array_equal(env.render(), long_frame)  # and after the other env rendered
    env.close()
    fresh.close()


def test_tracking_camera_keeps_the_robot_in_frame():
    gc.collect()
    far = 20.0  # metres run since the reset, on top of the 600 steps
    for scale in (1.5, 0.5):
        counts = {}
        for camera in ("tracking", "free"):
            config = {"distance": 4.0}
            if camera == "free":  # Gymnasium's own camera, fixed in the world
                config["type"] = mujoco.mjtCamera.mjCAMERA_FREE
            env = gym.make(
                "C2HalfCheetah-v0",
                morph=np.full(6, scale),
                render_mode="rgb_array",
                width=96,
                height=96,
                default_camera_config=config,
            )
            env.reset(seed=0)
            env.action_space.seed(0)
            env.render()
            for _ in range(600):
                env.step(env.action_space.sample())
            u = env.unwrapped
            u.data.qpos[0] += far
            mujoco.mj_forward(u.model, u.data)
            counts[camera] = robot_pixels(env.render())[24:72, 24:72].sum()  # centre half
            env.close()
        assert counts["tracking"] > 50, (scale, counts)
        assert counts["free"] == 0, (scale, counts)


def test_tracking_camera_settings_and_physics():
    env = gym.make("C2Hopper-v0", render_mode="rgb_array", width=32, height=32)
    renderer = env.unwrapped.mujoco_renderer
    config = renderer.default_cam_config
    assert config["type"] == mujoco.mjtCamera.mjCAMERA_TRACKING and config["trackbodyid"] == 1
    assert config["distance"] == 3.0 and renderer.camera_id is None  # Hopper-v5's distance
    # The camera is a renderer setting: the model is the stock one, physics included.
    stock = make_stock("C2Hopper-v0")
    for name, value in array_fields(stock.unwrapped.model).items():
        assert np.array_equal(array_fields(env.unwrapped.model)[name], value), name
    # A camera of the user's choice is left alone.
    chosen = gym.make("C2Hopper-v0", render_mode="rgb_array", camera_name="track")
    assert chosen.unwrapped.mujoco_renderer.camera_id == 0
    custom = gym.make("C2Hopper-v0", default_camera_config={"distance": 9.0, "trackbodyid": 2})
    config = custom.unwrapped.mujoco_renderer.default_cam_config
    assert config["distance"] == 9.0 and config["trackbodyid"] == 2


# ---------------------------------------------------------------------------- all MuJoCo envs
OBS_KWARGS = [
    ("C2HalfCheetah-v0", {}),
    ("C2HalfCheetah-v0", {"exclude_current_positions_from_observation": False}),
    ("C2Ant-v0", {}),
    ("C2Ant-v0", {"include_cfrc_ext_in_observation": False}),
    (
        "C2Ant-v0",
        {
            "include_cfrc_ext_in_observation": False,
            "exclude_current_positions_from_observation": False,
        },
    ),
    ("C2Hopper-v0", {}),
    ("C2Walker2d-v0", {"exclude_current_positions_from_observation": False}),
    ("C2Swimmer-v0", {}),
    ("C2Humanoid-v0", {}),
    (
        "C2Humanoid-v0",
        {"include_cinert_in_observation": False, "include_cvel_in_observation": False},
    ),
]


@pytest.mark.parametrize(("env_id", "kwargs"), OBS_KWARGS)
def test_observation_structure_is_exactly_the_observation(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(env.action_space.sample())
    structure = u.observation_structure
    assert "skipped_qpos" not in structure and all(size > 0 for size in structure.values())
    assert sum(structure.values()) == obs.shape[0] == env.observation_space.shape[0]
    # Each part is where the structure says, in order.
    start = dict(zip(structure, np.cumsum([0, *structure.values()]), strict=False))
    qpos = obs[start["qpos"] : start["qpos"] + structure["qpos"]]
    assert np.array_equal(qpos, u.data.qpos[u.model.nq - structure["qpos"] :])
    qvel = u.data.qvel
    if env_id in ("C2Hopper-v0", "C2Walker2d-v0"):
        qvel = np.clip(qvel, -10, 10)  # as Hopper-v5 and Walker2d-v5 observe it
    assert np.array_equal(obs[start["qvel"] : start["qvel"] + structure["qvel"]], qvel)
    assert np.array_equal(obs[start["morph"] :], u.morph)
    if env_id == "C2Ant-v0" and kwargs == {"include_cfrc_ext_in_observation": False}:
        assert structure == {"qpos": 13, "qvel": 14, "morph": 8}  # 27 + 8 = 35


@pytest.mark.parametrize("env_id", ALL_IDS)
@pytest.mark.parametrize("bad", ["inf", "-inf", "nan", "one inf"])
def test_non_finite_actions_truncate_with_a_physics_error(env_id, bad):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    n = env.action_space.shape[0]
    action = {
        "inf": np.full(n, np.inf),
        "-inf": np.full(n, -np.inf),
        "nan": np.full(n, np.nan),
        "one inf": np.r_[np.inf, np.zeros(n - 1)],
    }[bad]
    after, reward, terminated, truncated, info = env.step(action)
    assert truncated and not terminated and reward == 0.0
    assert "non-finite action" in info["physics_error"]
    assert np.array_equal(after, obs)  # the last valid observation
    env.reset(seed=0)
    _, reward, _, truncated, info = env.step(np.zeros(n, dtype=np.float32))
    assert not truncated and "physics_error" not in info and np.isfinite(reward)


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_mass_models(env_id):
    n = N_PARAMS[env_id]
    stock = make_stock(env_id).unwrapped.model
    stock_total = stock.body_mass.sum()
    # The default design is the stock model under either mass model.
    fixed = gym.make(env_id, mass_model="fixed_total").unwrapped
    for name, value in array_fields(stock).items():
        assert np.array_equal(array_fields(fixed.model)[name], value), name
    for seed, m in enumerate((np.full(n, 1.5), np.full(n, 0.5), random_design(env_id, 9))):
        density = gym.make(env_id, morph=m).unwrapped.model
        fixed.reset(seed=seed, options={"morph": m})
        total = fixed.model.body_mass.sum()
        assert total == pytest.approx(stock_total, rel=1e-12)
        assert not np.isclose(density.body_mass.sum(), stock_total, rtol=1e-3)
        # One factor for every body: the distribution still follows the geometry.
        ratio = fixed.model.body_mass[1:] / density.body_mass[1:]
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)
        np.testing.assert_allclose(
            fixed.model.body_inertia[1:], density.body_inertia[1:] * ratio[0], rtol=1e-12
        )
    with pytest.raises(ValueError, match="mass_model.*density.*fixed_total"):
        gym.make(env_id, mass_model="constant")


def test_fixed_total_mass_exports_its_masses(tmp_path):
    env = gym.make("C2HalfCheetah-v0", morph=np.full(6, 1.4), mass_model="fixed_total")
    report = env.unwrapped.export_design(tmp_path / "robot.xml")
    loaded = mujoco.MjModel.from_xml_path(str(tmp_path / "robot.xml"))
    np.testing.assert_allclose(loaded.body_mass, env.unwrapped.model.body_mass, rtol=1e-12)
    assert report["total_mass_kg"] == pytest.approx(14.0, rel=1e-12)


# ---------------------------------------------------------------------------- arguments
@pytest.mark.parametrize("env_id", list(ALL_STOCK))
def test_a_non_finite_reward_weight_is_refused_at_construction(env_id):
    with pytest.raises(ValueError, match=r"ctrl_cost_weight = inf must be a finite number"):
        gym.make(env_id, ctrl_cost_weight=float("inf"))
    with pytest.raises(ValueError, match=r"forward_reward_weight = nan must be a finite number"):
        gym.make(env_id, forward_reward_weight=float("nan"))


def test_an_mjcf_env_refuses_a_bad_frame_skip_and_noise_scale():
    from c2envs.mjcf_env import MJCFEnv

    xml = Path(gym.envs.mujoco.__file__).parent / "assets" / "hopper.xml"
    for kwargs, message in (
        ({"frame_skip": 0}, r"frame_skip = 0 is outside the allowed range \[1, inf\)"),
        ({"frame_skip": -1}, r"frame_skip = -1 is outside the allowed range \[1, inf\)"),
        ({"reset_noise_scale": float("nan")}, r"reset_noise_scale = nan must be a finite"),
        ({"ctrl_cost_weight": float("-inf")}, r"ctrl_cost_weight = -inf must be a finite"),
    ):
        with pytest.raises(ValueError, match=message):
            MJCFEnv(xml, **kwargs)
        with pytest.raises(ValueError, match=message):
            c2envs.make_morph_env(xml, {"thigh": {"capsules": ["thigh_geom"]}}, **kwargs)
    env = MJCFEnv(xml, frame_skip=2)
    assert env.dt == pytest.approx(2 * env.model.opt.timestep)


# ---------------------------------------------------------------------------- MuJoCo's log
def test_mujoco_warnings_go_to_the_logger_not_to_a_file_in_the_working_folder(tmp_path, caplog):
    # The autouse fixture made tmp_path the working folder; MuJoCo's own handler would append
    # the warning to ./MUJOCO_LOG.TXT.
    assert Path.cwd() == tmp_path
    env = gym.make("C2HalfCheetah-v0")
    env.reset(seed=0)
    env.unwrapped.data.qvel[0] = np.nan
    with caplog.at_level("WARNING", logger="c2envs.mujoco"):
        *_, info = env.step(np.zeros(6, dtype=np.float32))
    assert "BADQVEL" in info["physics_error"]  # MuJoCo still counts it in mjData
    assert [r.name for r in caplog.records] == ["c2envs.mujoco"]
    assert "Nan, Inf or huge value in QVEL" in caplog.records[0].getMessage()
    assert list(tmp_path.iterdir()) == []


def test_a_warning_handler_the_user_set_is_kept():
    code = (
        "import mujoco\n"
        "mine = lambda message: None\n"
        "mujoco.set_mju_user_warning(mine)\n"
        "import c2envs\n"
        "assert mujoco.get_mju_user_warning() is mine\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
