"""C2Quadruped-v0: env contract, URDF generation, CPG gaits, robustness."""

from __future__ import annotations

import copy
import os
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest
import yourdfpy
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import c2envs  # noqa: F401  (registers the ids)
from c2envs.quadruped import GAITS, C2QuadrupedEnv
from c2envs.quadruped_urdf import LEG_NAMES, MORPH_NAMES, NOMINAL_DIMENSIONS

ENV_ID = "C2Quadruped-v0"
RHO = 1240.0 * 0.2  # default PLA density times effective fill
FIXED_MASS = 0.1066
RANDOM_DESIGN = np.random.default_rng(7).uniform(0.5, 1.5, 6)


@pytest.fixture
def env() -> C2QuadrupedEnv:
    e = C2QuadrupedEnv()
    yield e
    e.close()


def _expected_sizes(morph: np.ndarray) -> dict[str, float]:
    return {name: NOMINAL_DIMENSIONS[name] * f for name, f in zip(MORPH_NAMES, morph, strict=True)}


# ---------------------------------------------------------------------- contract
def test_registration_spaces_and_structure() -> None:
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == 1000
    u = env.unwrapped
    assert u.morph_names == MORPH_NAMES
    np.testing.assert_array_equal(u.default_morph, np.ones(6))
    np.testing.assert_array_equal(u.morph_space.low, 0.5)
    np.testing.assert_array_equal(u.morph_space.high, 1.5)
    structure = u.observation_structure
    assert list(structure)[-1] == "morph" and structure["morph"] == 6
    assert "joint_pos" in structure
    assert sum(structure.values()) == env.observation_space.shape[0] == 46
    assert sum(v for k, v in structure.items() if k != "morph") == 40  # the paper's state
    np.testing.assert_array_equal(env.observation_space.low[-6:], 0.5)
    np.testing.assert_array_equal(env.observation_space.high[-6:], 1.5)
    assert env.action_space.shape == (4,)
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[-6:], np.ones(6))
    assert env.observation_space.contains(obs)
    env.close()


@pytest.mark.parametrize("morph", [None, RANDOM_DESIGN], ids=["default", "random"])
def test_gymnasium_and_sb3_checkers(morph: np.ndarray | None) -> None:
    env = gym.make(ENV_ID, morph=morph, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # unbounded physical obs
        check_env(env)
        sb3_check_env(env)
    env.close()


def test_design_via_construction_and_reset_options_persists() -> None:
    env = gym.make(ENV_ID, morph=RANDOM_DESIGN)
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[-6:], RANDOM_DESIGN)
    obs, _ = env.reset(options={"morph": {"front_leg_length": 1.4, "rear_leg_radius": 0.6}})
    expected = RANDOM_DESIGN.copy()
    expected[[2, 5]] = [1.4, 0.6]
    np.testing.assert_array_equal(obs[-6:], expected)
    np.testing.assert_array_equal(env.unwrapped.morph, expected)
    for _ in range(3):
        obs, *_ = env.step(env.action_space.sample())
        np.testing.assert_array_equal(obs[-6:], expected)
    obs, _ = env.reset()  # no options: the design persists
    np.testing.assert_array_equal(obs[-6:], expected)
    env.unwrapped.morph = np.ones(6)  # property setter
    obs, _ = env.reset()
    np.testing.assert_array_equal(obs[-6:], np.ones(6))
    env.close()


BAD_DESIGNS = [
    [1.0] * 5,
    [1.0] * 7,
    [0.4] + [1.0] * 5,
    [1.0] * 5 + [1.6],
    [np.nan] * 6,
    [np.inf] + [1.0] * 5,
    ["wide"] + [1.0] * 5,
    {"leg_length": 1.0},
    {"body_width": 2.0},
]


@pytest.mark.parametrize("bad", BAD_DESIGNS, ids=lambda b: repr(b)[:30])
def test_bad_designs_raise_and_env_keeps_working(bad) -> None:
    with pytest.raises(ValueError):
        gym.make(ENV_ID, morph=bad)
    env = gym.make(ENV_ID, morph=RANDOM_DESIGN)
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.reset(options={"morph": bad})
    with pytest.raises(ValueError):
        env.unwrapped.set_morph(bad)
    np.testing.assert_array_equal(env.unwrapped.morph, RANDOM_DESIGN)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, _, _, truncated, info = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs)) and not truncated and "physics_error" not in info
    np.testing.assert_array_equal(obs[-6:], RANDOM_DESIGN)
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"physics_dt": 0.0}, r"physics_dt = 0.0 must be a finite number in \(0, inf\)"),
        ({"physics_dt": float("inf")}, r"physics_dt = inf must be a finite number"),
        ({"alpha_1": float("nan")}, r"alpha_1 = nan must be a number \(not NaN\)"),
        ({"cpg_frequency": float("nan")}, r"cpg_frequency = nan must be a number"),
    ],
)
def test_bad_numeric_arguments_are_refused_at_construction(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        C2QuadrupedEnv(**kwargs)
    # An infinity that means "no limit" stays allowed: the flip test never fires.
    env = C2QuadrupedEnv(max_tilt=float("inf"))
    env.reset(seed=0)
    assert np.isfinite(env.step(env.action_space.sample())[0]).all()
    env.close()


def test_clip_morph() -> None:
    env = C2QuadrupedEnv(morph=[2.0, 0.1, 1.0, 1.0, 1.0, 1.0], clip_morph=True)
    np.testing.assert_array_equal(env.morph, [1.5, 0.5, 1, 1, 1, 1])
    env.close()


def test_vector_env_per_env_designs() -> None:
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync")
    designs = [np.full(6, 0.7), RANDOM_DESIGN]
    envs.set_attr("morph", designs)
    obs, _ = envs.reset(seed=1)
    np.testing.assert_array_equal(obs[:, -6:], np.stack(designs))
    for _ in range(20):
        obs, *_ = envs.step(envs.action_space.sample())
    np.testing.assert_array_equal(obs[:, -6:], np.stack(designs))
    got = envs.get_attr("morph")
    np.testing.assert_array_equal(np.stack(got), np.stack(designs))
    # Different bodies, different physics: the standing heights differ.
    assert abs(obs[0, 2] - obs[1, 2]) > 1e-3
    obs, _ = envs.reset(options={"morph": np.full(6, 1.2)})
    np.testing.assert_array_equal(obs[:, -6:], np.full((2, 6), 1.2))
    envs.close()


def test_seeding_same_seed_same_trajectory() -> None:
    def rollout(env: C2QuadrupedEnv, seed: int) -> np.ndarray:
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(123)
        out = [obs]
        for _ in range(150):
            out.append(env.step(rng.uniform(-1, 1, 4))[0])
        return np.array(out)

    a_env, b_env = C2QuadrupedEnv(morph=RANDOM_DESIGN), C2QuadrupedEnv(morph=RANDOM_DESIGN)
    a = rollout(a_env, 5)
    np.testing.assert_array_equal(a, rollout(b_env, 5))
    np.testing.assert_array_equal(a, rollout(a_env, 5))  # same env, reset again
    a_env.reset(options={"morph": np.ones(6)})  # a rebuild in between changes nothing
    a_env.reset(options={"morph": RANDOM_DESIGN})
    np.testing.assert_array_equal(a, rollout(a_env, 5))
    assert not np.array_equal(a[0], rollout(b_env, 6)[0])

    # Private clients: stepping two envs interleaved matches stepping them alone.
    ref_default = rollout(C2QuadrupedEnv(), 5)
    c_env = C2QuadrupedEnv()
    a_env.reset(seed=5)
    c_env.reset(seed=5)
    rng = np.random.default_rng(123)
    for t in range(150):
        action = rng.uniform(-1, 1, 4)
        obs_a = a_env.step(action)[0]
        obs_c = c_env.step(action)[0]
        np.testing.assert_array_equal(obs_a, a[t + 1])
        np.testing.assert_array_equal(obs_c, ref_default[t + 1])
    for e in (a_env, b_env, c_env):
        e.close()


# ---------------------------------------------------------------------- observation, reward
def test_observation_layout_and_reward(env: C2QuadrupedEnv) -> None:
    obs0, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs0[20:24], obs0[12:16])  # history starts at the state
    np.testing.assert_array_equal(obs0[36:40], 0.0)
    obs1, r1, *_ = env.step(np.array([0.2, -0.4, 1.7, 0.0]))
    obs2, r2, _, _, info = env.step(np.array([0.5, 0.5, -0.5, -0.5]))
    np.testing.assert_array_equal(obs2[20:24], obs1[12:16])
    np.testing.assert_array_equal(obs2[24:28], obs0[12:16])
    np.testing.assert_array_equal(obs2[28:32], obs1[16:20])
    np.testing.assert_array_equal(obs1[36:40], [0.2, -0.4, 1.0, 0.0])  # clipped
    joints = env._bullet.getJointStates(env._robot, range(4))
    np.testing.assert_allclose(obs2[12:16], [j[0] for j in joints])
    pos, quat = env._bullet.getBasePositionAndOrientation(env._robot)
    np.testing.assert_allclose(obs2[:3], pos)
    np.testing.assert_allclose(obs2[3:6], p.getEulerFromQuaternion(quat))
    a = np.array([0.5, 0.5, -0.5, -0.5])
    # Defaults (paper scale): alpha_1 = 1 ms, alpha_2 = 0.1, alpha_3 = 1 per step.
    expected = (obs2[0] - obs1[0]) / 0.001 - 0.1 * a @ a + 1.0
    assert r2 == pytest.approx(expected)
    assert info["reward_forward"] == pytest.approx((obs2[0] - obs1[0]) / 0.001)
    assert info["reward_ctrl"] == pytest.approx(-0.1)
    assert info["reward_constant"] == 1.0
    assert info["x_velocity"] == pytest.approx((obs2[0] - obs1[0]) / env.dt)

    # The physical scale: reward = forward velocity minus a small action cost.
    env2 = C2QuadrupedEnv(alpha_1=0.01, alpha_2=0.01, alpha_3=0.0)
    o1, _ = env2.reset(seed=0)
    o2, r, _, _, info = env2.step(np.ones(4))
    assert r == pytest.approx(info["x_velocity"] - 0.04)
    env2.close()


def test_termination_on_flip_and_fall(env: C2QuadrupedEnv) -> None:
    env.reset(seed=0)
    for _ in range(20):
        _, _, terminated, truncated, _ = env.step(GAITS["trot"])
        assert not terminated and not truncated
    bc = env._bullet
    bc.resetBasePositionAndOrientation(
        env._robot, [0, 0, 0.2], p.getQuaternionFromEuler([3.0, 0, 0])
    )
    assert env.step(GAITS["trot"])[2]
    env.reset(seed=0)
    bc.resetBasePositionAndOrientation(env._robot, [0, 0, 0.03], [0, 0, 0, 1])
    assert env.step(GAITS["trot"])[2]  # below 0.015 + 0.5 * 0.08 = 0.055 m


def test_physics_failure_truncates_without_raising(env: C2QuadrupedEnv) -> None:
    env.reset(seed=0)
    last, *_ = env.step(GAITS["walk"])
    env._bullet.resetBaseVelocity(env._robot, [np.nan] * 3, [0.0] * 3)
    obs, reward, terminated, truncated, info = env.step(GAITS["walk"])
    assert truncated and not terminated and reward == 0.0
    assert "physics_error" in info
    np.testing.assert_array_equal(obs, last)  # the last finite observation
    obs, _ = env.reset(seed=0)
    for _ in range(10):
        obs, _, _, truncated, info = env.step(GAITS["walk"])
    assert np.all(np.isfinite(obs)) and not truncated and "physics_error" not in info
    obs, _, _, truncated, info = env.step(np.array([np.nan, 0.0, 0.0, 0.0]))
    assert truncated and "physics_error" in info


# ---------------------------------------------------------------------- the robot
def test_design_changes_urdf_sizes_and_masses(env: C2QuadrupedEnv, tmp_path) -> None:
    for morph in (np.ones(6), RANDOM_DESIGN, np.array([0.5, 1.5, 0.5, 1.5, 1.5, 0.5])):
        env.reset(options={"morph": morph})
        size = _expected_sizes(morph)
        path = tmp_path / "robot.urdf"
        info = env.export_design(path)
        assert info["path"] == str(path)
        assert info["morph"] == pytest.approx(dict(zip(MORPH_NAMES, morph, strict=True)))
        for name, value in size.items():
            assert info["dimensions_m"][name] == pytest.approx(value)

        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
        body = urdf.link_map["body"]
        box = [size["body_length"], size["body_width"], NOMINAL_DIMENSIONS["body_height"]]
        np.testing.assert_allclose(body.collisions[0].geometry.box.size, box)
        np.testing.assert_allclose(body.visuals[0].geometry.box.size, box)
        body_mass = RHO * np.prod(box) + FIXED_MASS
        assert body.inertial.mass == pytest.approx(body_mass)
        assert info["link_mass_kg"]["body"] == pytest.approx(body_mass)
        # Solid box inertia of the whole body mass.
        assert body.inertial.inertia[0, 0] == pytest.approx(
            body_mass * (box[1] ** 2 + box[2] ** 2) / 12
        )
        total = body_mass
        for leg in LEG_NAMES:
            part = "front" if leg.endswith("front") else "rear"
            length, radius = size[f"{part}_leg_length"], size[f"{part}_leg_radius"]
            link = urdf.link_map[f"{leg}_leg"]
            cyl = link.collisions[0].geometry.cylinder
            assert (cyl.length, cyl.radius) == pytest.approx((length, radius))
            mass = RHO * np.pi * radius**2 * length
            assert link.inertial.mass == pytest.approx(mass)
            assert link.inertial.inertia[0, 0] == pytest.approx(
                mass * (3 * radius**2 + length**2) / 12
            )
            total += mass
            joint = urdf.joint_map[f"{leg}_hip"]
            np.testing.assert_allclose(joint.axis, [0, -1, 0])  # + swings the foot forward
            assert joint.limit.effort == pytest.approx(0.22)
            assert joint.limit.velocity == pytest.approx(10.5)
        assert info["total_mass_kg"] == pytest.approx(total)

        # The live simulation matches the file.
        bc = env._bullet
        assert bc.getDynamicsInfo(env._robot, -1)[0] == pytest.approx(body_mass)
        np.testing.assert_allclose(bc.getCollisionShapeData(env._robot, -1)[0][3], box)
        for j, leg in enumerate(LEG_NAMES):
            part = "front" if leg.endswith("front") else "rear"
            dims = bc.getCollisionShapeData(env._robot, j)[0][3]
            np.testing.assert_allclose(
                dims[:2], [size[f"{part}_leg_length"], size[f"{part}_leg_radius"]]
            )


def test_default_robot_mass_and_dimensions(env: C2QuadrupedEnv) -> None:
    dims = env.dimensions
    assert (dims.body_length, dims.body_width, dims.body_height) == (0.16, 0.08, 0.03)
    assert dims.total_mass == pytest.approx(0.2178, abs=1e-4)
    assert pytest.approx(4 * 0.0134 + 0.007 + 2 * 0.020 + 2 * 0.003) == FIXED_MASS


def test_exported_urdf_loads_in_pybullet_and_yourdfpy(env: C2QuadrupedEnv, tmp_path) -> None:
    env.reset(options={"morph": RANDOM_DESIGN})
    path = tmp_path / "design.urdf"
    info = env.export_design(path)
    urdf = yourdfpy.URDF.load(str(path))
    assert len(urdf.robot.links) == 5 and len(urdf.robot.joints) == 4
    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(
            str(path),
            flags=p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER,
            physicsClientId=client,
        )
        assert p.getNumJoints(body, physicsClientId=client) == 4
        masses = [p.getDynamicsInfo(body, i, physicsClientId=client)[0] for i in range(-1, 4)]
        assert sum(masses) == pytest.approx(info["total_mass_kg"])
        names = [p.getJointInfo(body, i, physicsClientId=client)[1].decode() for i in range(4)]
        assert names == [f"{leg}_hip" for leg in LEG_NAMES]
    finally:
        p.disconnect(client)


def test_extreme_designs_run_1000_steps() -> None:
    designs = [
        np.full(6, 0.5),
        np.full(6, 1.5),
        np.array([0.5, 1.5] * 3),
        np.array([1.5, 0.5] * 3),
        np.array([0.5, 0.5, 0.5, 0.5, 1.5, 1.5]),  # short body, long rear legs
        np.array([0.5, 0.5, 1.5, 1.5, 1.5, 1.5]),  # narrow and tall
        np.array([1.5, 1.5, 1.5, 1.5, 0.5, 0.5]),
    ]
    env = C2QuadrupedEnv()
    rng = np.random.default_rng(0)
    for morph in designs:
        obs, _ = env.reset(seed=0, options={"morph": morph})
        # No design starts inside the floor: the spawn has clearance under its lowest point.
        assert env._bullet.getContactPoints(env._robot) == ()
        for _ in range(1000):
            obs, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 4))
            assert np.all(np.isfinite(obs)) and "physics_error" not in info
            if terminated or truncated:
                obs, _ = env.reset()
    env.close()


def _joint_angles(env: C2QuadrupedEnv, action: np.ndarray, steps: int) -> np.ndarray:
    env.reset(seed=0)
    return np.array([env.step(action)[0][12:16] for _ in range(steps)])


def test_trot_diagonals_in_phase_lateral_pairs_in_anti_phase(env: C2QuadrupedEnv) -> None:
    q = _joint_angles(env, GAITS["trot"], 200)[100:]  # after 1 s
    c = np.corrcoef(q.T)
    lf, rf, lh, rh = range(4)
    assert c[lf, rh] > 0.9 and c[rf, lh] > 0.9  # diagonals
    assert c[lf, lh] < -0.9 and c[rf, rh] < -0.9  # same-side (lateral) pairs
    assert c[lf, rf] < -0.9 and c[lh, rh] < -0.9  # front pair, rear pair


def test_gait_phase_patterns(env: C2QuadrupedEnv) -> None:
    expected = {  # sign of the correlation of LF with RF, LH, RH
        "pace": (-1, 1, -1),
        "bound": (1, -1, -1),
        "walk": (-1, 0, 0),  # quarter-period offsets: uncorrelated
    }
    for gait, signs in expected.items():
        q = _joint_angles(env, GAITS[gait], 200)[100:]
        c = np.corrcoef(q.T)[0, 1:]
        for ci, s in zip(c, signs, strict=True):
            assert (abs(ci) < 0.3) if s == 0 else (ci * s > 0.9), (gait, c)


def test_servo_speed_limits_the_amplitude(env: C2QuadrupedEnv) -> None:
    q = _joint_angles(env, GAITS["trot"], 200)[100:]
    amplitude = (q.max(axis=0) - q.min(axis=0)) / 2
    # Commanded 0.4 rad at 10 Hz needs 25 rad/s; 10.5 rad/s allows about 0.26 rad.
    assert np.all((amplitude > 0.2) & (amplitude < 0.28))
    fast = C2QuadrupedEnv(servo_speed=100.0)
    q = _joint_angles(fast, GAITS["trot"], 200)[100:]
    assert np.all((q.max(axis=0) - q.min(axis=0)) / 2 > 0.35)
    fast.close()


def test_gaits_move_the_robot_differently(env: C2QuadrupedEnv) -> None:
    paths = {}
    for gait, action in GAITS.items():
        env.reset(seed=0)
        paths[gait] = np.array([env.step(action)[0][[0, 1, 5]] for _ in range(300)])
        if gait != "trot":  # trot's mirror-image diagonal pairs make little headway
            assert paths[gait][-1, 0] > 0.2, gait
    names = list(paths)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            rms = np.sqrt(np.mean((paths[a] - paths[b]) ** 2))
            assert rms > 0.02, (a, b, rms)


# ---------------------------------------------------------------------- rest posture, direction
LONG_REAR = [np.array([1, 1, 0.8, 1, 1.3, 1]), np.array([1, 1, 1, 1, 1.5, 1])]


@pytest.mark.parametrize("morph", [*LONG_REAR, np.array([1, 1, 1.3, 1, 0.8, 1])])
def test_level_neutral_stands_the_legs_vertical(morph: np.ndarray) -> None:
    env = C2QuadrupedEnv(morph=morph, reset_noise_scale=0.0, cpg_amplitude=0.0, cpg_offset=0.0)
    dims = env.dimensions
    spacing = dims.body_length - dims.front_leg_radius - dims.rear_leg_radius
    dl = dims.rear_leg_length - dims.front_leg_length
    assert env.rest_pitch == pytest.approx(np.arcsin(dl / spacing))
    assert env.hip_neutral_angle == env.rest_pitch
    obs, _ = env.reset(seed=0)
    assert obs[4] == pytest.approx(env.rest_pitch)
    np.testing.assert_allclose(obs[12:16] - obs[4], 0.0, atol=1e-9)  # legs along gravity
    for _ in range(50):
        obs, _, terminated, _, _ = env.step(np.zeros(4))
        assert not terminated
    forces = env.contact_forces()
    assert not forces[0].any() and np.all(forces[1:, 2] > 0)  # on four feet, body clear
    assert forces[:, 2].sum() == pytest.approx(9.81 * dims.total_mass, rel=0.02)
    assert obs[4] == pytest.approx(env.rest_pitch, abs=0.02)
    # The paper's hip zero: legs perpendicular to the body, pitch atan instead of asin.
    paper = C2QuadrupedEnv(morph=morph, hip_neutral=0.0, reset_noise_scale=0.0)
    assert paper.rest_pitch == pytest.approx(np.arctan2(dl, spacing))
    assert paper.hip_neutral_angle == 0.0
    obs, _ = paper.reset(seed=0)
    np.testing.assert_allclose(obs[12:16], 0.0, atol=1e-9)
    for e in (env, paper):
        e.close()


def _distances(env: C2QuadrupedEnv, steps: int = 200) -> dict[str, float]:
    out = {}
    for gait, action in GAITS.items():
        env.reset(seed=0)
        for _ in range(steps):
            obs, _, terminated, _, _ = env.step(action)
            if terminated:
                break
        out[gait] = obs[0]
    return out


@pytest.mark.parametrize("morph", [*LONG_REAR, np.array([0.8, 0.92, 0.53, 0.62, 1.17, 1.15])])
def test_long_rear_legs_walk_forwards_only_with_levelled_legs(morph: np.ndarray) -> None:
    # The cause of issue 12: with the paper's hip zero the body's nose-down rest pitch tilts
    # every leg backwards, and every classic gait walks backwards.
    paper = C2QuadrupedEnv(morph=morph, hip_neutral=0.0)
    backwards = _distances(paper)
    assert max(backwards.values()) < -0.2, backwards
    # Legs levelled to the rest pitch: the best classic gait walks forwards.
    env = C2QuadrupedEnv(morph=morph)
    forwards = _distances(env)
    assert max(forwards.values()) > 0.3, forwards
    for e in (env, paper):
        e.close()


@pytest.mark.parametrize("bad", ["vertical", np.nan, 2.0, -1.6])
def test_bad_hip_neutral_raises(bad) -> None:
    with pytest.raises(ValueError, match="hip_neutral"):
        C2QuadrupedEnv(hip_neutral=bad)


def test_unwrapped_offsets_cross_plus_minus_one_smoothly() -> None:
    env = C2QuadrupedEnv(unwrap_offsets=True)
    env.reset(seed=0)
    for _ in range(100):
        env.step(np.array([0.95, 0.0, 0.5, -0.5]))
    np.testing.assert_allclose(env.cpg.varphi, np.pi * np.array([0.95, 0.0, 0.5, -0.5]))
    lead = env.cpg.phase[0] - env.cpg.phase[1]
    # -0.95 is 0.1 pi further round the circle from 0.95, not 1.9 pi back.
    env.step(np.array([-0.95, 0.0, 0.5, -0.5]))
    np.testing.assert_allclose(env.cpg.varphi, np.pi * np.array([1.05, 0.0, 0.5, -0.5]))
    for _ in range(10):
        env.step(np.array([-0.95, 0.0, 0.5, -0.5]))
    assert env.cpg.phase[0] - env.cpg.phase[1] == pytest.approx(lead + 0.1 * np.pi, abs=1e-3)
    env.reset(seed=0)  # the reset clears the command
    np.testing.assert_array_equal(env.cpg.varphi, 0.0)
    env.close()
    literal = C2QuadrupedEnv()  # the default, varphi = pi a: 1.9 pi back, a slip
    literal.reset(seed=0)
    literal.step(np.array([0.95, 0.0, 0.5, -0.5]))
    literal.step(np.array([-0.95, 0.0, 0.5, -0.5]))
    np.testing.assert_allclose(literal.cpg.varphi, np.pi * np.array([-0.95, 0.0, 0.5, -0.5]))
    literal.close()


def test_zero_action_gait_shifts_the_action_and_nothing_else() -> None:
    """With zero_action_gait="walk", the zero action replays the walk of the default env
    step for step, and gait_action maps every classic gait to the action that holds it."""
    shifted, plain = C2QuadrupedEnv(zero_action_gait="walk"), C2QuadrupedEnv()
    np.testing.assert_array_equal(shifted.gait_action("walk"), 0.0)
    assert shifted.action_space.contains(shifted.gait_action("trot"))
    np.testing.assert_array_equal(plain.gait_action("walk"), GAITS["walk"])
    # trot - walk = [0, 0, 1.5, -0.5]: 1.5 is the same offset as -0.5 (2 pi apart)
    np.testing.assert_allclose(shifted.gait_action("trot"), [0.0, 0.0, -0.5, -0.5])
    shifted.reset(seed=3)
    plain.reset(seed=3)
    for _ in range(50):
        obs_s, r_s, *_ = shifted.step(np.zeros(4))
        obs_p, r_p, *_ = plain.step(GAITS["walk"])
        # the observation's prev_action and the action cost see the agent's action
        np.testing.assert_array_equal(obs_s[:36], obs_p[:36])
        assert r_s - r_p == pytest.approx(plain.alpha_2 * float(GAITS["walk"] @ GAITS["walk"]))
    np.testing.assert_allclose(shifted.cpg.varphi, np.pi * GAITS["walk"])
    for gait in GAITS:  # the same offsets, modulo 2 pi
        shifted.step(shifted.gait_action(gait))
        d = (shifted.cpg.varphi - np.pi * GAITS[gait]) / (2 * np.pi)
        np.testing.assert_allclose(d, np.round(d), atol=1e-12)
    shifted.close()
    plain.close()


@pytest.mark.parametrize("bad", ["gallop", 0.5, ["walk"]])
def test_bad_zero_action_gait_raises(bad) -> None:
    with pytest.raises(ValueError, match="zero_action_gait"):
        C2QuadrupedEnv(zero_action_gait=bad)


def test_gait_action_rejects_unknown_gaits() -> None:
    env = C2QuadrupedEnv()
    with pytest.raises(ValueError, match="gait must be one of"):
        env.gait_action("gallop")
    with pytest.raises(ValueError, match="4 finite"):
        env.gait_action([0.0, 1.0])
    np.testing.assert_array_equal(env.gait_action([0.0, 3.0, -0.5, 0.5]), GAITS["walk"])
    env.close()


# ---------------------------------------------------------------------- rendering, lifecycle
def test_render_rgb_frames_differ_between_designs() -> None:
    env = C2QuadrupedEnv(render_mode="rgb_array", width=96, height=72)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (72, 96, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not blank
    env.reset(seed=0, options={"morph": np.full(6, 1.5)})
    other = env.render()
    assert np.abs(frame.astype(int) - other).mean() > 1
    env.close()
    assert C2QuadrupedEnv().render() is None


def test_close_removes_temp_dir_and_is_idempotent() -> None:
    env = C2QuadrupedEnv()
    tmpdir = env._tmpdir
    assert os.path.isfile(os.path.join(tmpdir, "quadruped.urdf"))
    env.close()
    env.close()
    assert not os.path.exists(tmpdir)


def test_pickle_and_deepcopy_keep_the_design() -> None:
    env = C2QuadrupedEnv(frame_skip=4)
    env.set_morph(RANDOM_DESIGN)
    for clone in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        np.testing.assert_array_equal(clone.morph, RANDOM_DESIGN)
        assert clone.frame_skip == 4
        clone.reset(seed=0)
        clone.close()
    env.close()


@pytest.mark.parametrize("close", ["env.close()\n", ""], ids=["closed", "left-open"])
def test_import_and_construction_print_nothing(close: str) -> None:
    """Also at exit with the env left open (PyBullet's client printed a TypeError then)."""
    code = (
        "import gymnasium as gym\nimport c2envs\n"
        "env = gym.make('C2Quadruped-v0')\nenv.reset(seed=0)\n"
        "env.step(env.action_space.sample())\n" + close
    )
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=root, check=True
    )
    assert out.stdout == "" and out.stderr == ""


def test_a_pickled_or_copied_env_rebuilds_on_its_own_files():
    """A copy must own its URDF folder and PyBullet client (EzPickle's own __setstate__ went
    through a temporary env whose finalizer removed them), or its next design change fails."""
    import copy
    import pickle

    env = C2QuadrupedEnv()
    env.set_morph([1.3] * 6)
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        assert np.allclose(clone.morph, 1.3)
        clone.set_morph([1.2] * 6)
        obs, _ = clone.reset(seed=0)
        assert np.allclose(obs[-6:], 1.2)
        clone.close()
    env.close()
