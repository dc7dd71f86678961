"""C2Hopper-v0, C2Walker2d-v0, C2Swimmer-v0, C2Humanoid-v0 (and the two paper envs where the
check is generic): limbs attached at every corner design, healthy ranges that follow the
design, the Humanoid's tied sides, extreme designs, tracked frames.

Stock equivalence (model and 300-step trajectories), env checkers, validation, persistence,
export and observation structure are tested for every MuJoCo env in test_mujoco_envs.py.
"""

import gc
import itertools
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from test_mujoco_envs import random_steps_stay_finite

import c2envs

NEW = ("C2Hopper-v0", "C2Walker2d-v0", "C2Swimmer-v0", "C2Humanoid-v0")
ALL = ("C2HalfCheetah-v0", "C2Ant-v0", *NEW)


pytestmark = pytest.mark.usefixtures("in_tmp_dir")  # MuJoCo writes MUJOCO_LOG.TXT


def test_registered():
    for env_id in NEW:
        assert env_id in c2envs.ENV_IDS and gym.spec(env_id).max_episode_steps == 1000
    assert gym.make("c2envs:C2Swimmer-v0").unwrapped.morph_names == ("torso", "mid", "back")
    assert gym.make("C2Humanoid-v0").unwrapped.morph_names == (
        "upper_arm",
        "lower_arm",
        "thigh",
        "shin",
    )


# ---------------------------------------------------------------------------- attachment
def geom_id(model: mujoco.MjModel, ref) -> int:
    if isinstance(ref, str):
        return model.geom(ref).id
    body, index = ref
    return model.body_geomadr[model.body(body).id] + index


def capsule_ends(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """The two end-cap centres of a capsule in its body's frame."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[geom])
    half = rot.reshape(3, 3)[:, 2] * model.geom_size[geom, 1]
    return np.array([model.geom_pos[geom] - half, model.geom_pos[geom] + half])


def in_parent_frame(model: mujoco.MjModel, body: int, point: np.ndarray) -> np.ndarray:
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_quat[body])
    return model.body_pos[body] + rot.reshape(3, 3) @ point


def attachments(env: gym.Env) -> list[tuple[str, int, int, np.ndarray]]:
    """(what, capsule geom, geom hanging from it, attachment point in the capsule's body).

    What hangs from an entry's capsule: the first geom of each body the entry moves
    (attached at the body's joint anchor, or its origin) and each geom it moves (at its
    centre).
    """
    u = env.unwrapped
    model = u.model
    out = []
    for entry in u.morph_spec.entries:
        capsule = geom_id(model, entry.capsules[0])
        carrier = model.geom_bodyid[capsule]
        moved = [(b, model.body(b).id, np.zeros(3)) for b in entry.bodies]
        moved += [(j, model.joint(j).bodyid[0], model.joint(j).pos) for j in entry.joints]
        for label, body, anchor in moved:
            assert model.body_parentid[body] == carrier
            point = in_parent_frame(model, body, anchor)
            out.append((f"{entry.name}: {label}", capsule, model.body_geomadr[body], point))
        for ref in entry.geoms:
            geom = geom_id(model, ref)
            body = model.geom_bodyid[geom]
            point = model.geom_pos[geom]
            if body != carrier:  # in a body hanging from the capsule's
                assert model.body_parentid[body] == carrier
                point = in_parent_frame(model, body, point)
            out.append((f"{entry.name}: geom {ref}", capsule, geom, point))
    return out


def gap(model: mujoco.MjModel, data: mujoco.MjData, a: int, b: int) -> float:
    """Distance between two geoms' surfaces (negative when they overlap)."""
    return mujoco.mj_geomDistance(model, data, a, b, 1.0, None)


@pytest.mark.parametrize("env_id", ALL)
def test_limbs_stay_attached_at_every_corner_design(env_id):
    stock = gym.make(env_id).unwrapped
    spec = stock.morph_spec
    n = len(stock.morph_names)
    reference = {what: (capsule, point) for what, capsule, _, point in attachments(stock)}
    env = gym.make(env_id)
    factor = {e.name: spec.parameter_index(e) for e in spec.entries}
    for corner in itertools.product((0.5, 1.5), repeat=n):
        env.reset(seed=0, options={"morph": np.array(corner)})
        model = env.unwrapped.model
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        for what, capsule, hanging, point in attachments(env):
            f = corner[factor[what.split(":")[0]]]
            stock_capsule, stock_point = reference[what]
            length = 2 * model.geom_size[capsule, 1]
            assert length == pytest.approx(f * 2 * stock.model.geom_size[stock_capsule, 1])
            # What hangs from the segment keeps its place at the segment's end (on it, for
            # every robot but HalfCheetah and the Humanoid's knees, hands and feet) ...
            to_end = np.linalg.norm(capsule_ends(model, capsule) - point, axis=1).min()
            stock_to_end = np.linalg.norm(
                capsule_ends(stock.model, stock_capsule) - stock_point, axis=1
            ).min()
            assert to_end == pytest.approx(f * stock_to_end, abs=1e-12), (corner, what)
            # ... and touches it.
            assert gap(model, data, capsule, hanging) <= 1e-9, (corner, what)


def test_the_humanoids_sides_are_tied():
    m = np.array([1.3, 0.7, 1.4, 0.6])
    model = gym.make("C2Humanoid-v0", morph=m).unwrapped.model
    stock = gym.make("C2Humanoid-v0").unwrapped.model
    for (part, f), side in itertools.product(
        zip(("uarm1", "larm", "thigh1", "shin1"), m, strict=True), ("right", "left")
    ):
        g = model.geom(f"{side}_{part}").id
        assert model.geom_size[g, 1] == pytest.approx(f * stock.geom_size[g, 1], rel=1e-12)
    for body in ("upper_arm", "lower_arm", "thigh", "shin", "foot"):
        right, left = model.body(f"right_{body}"), model.body(f"left_{body}")
        assert right.mass == pytest.approx(left.mass, rel=1e-12)
        np.testing.assert_allclose(right.pos * [1, -1, 1], left.pos, atol=1e-12)


# ---------------------------------------------------------------------------- termination
# (env id, stock healthy range, qpos index of the torso height)
HEALTHY = [
    ("C2Hopper-v0", (0.7, np.inf), 1),
    ("C2Walker2d-v0", (0.8, 2.0), 1),
    ("C2Humanoid-v0", (1.0, 2.0), 2),
]


@pytest.mark.parametrize(("env_id", "stock_range", "z"), HEALTHY)
def test_healthy_range_follows_the_design(env_id, stock_range, z):
    env = gym.make(env_id, reset_noise_scale=0.0)
    u = env.unwrapped
    stock_height = u.init_qpos[z]
    assert u.healthy_z_range == stock_range
    n = len(u.morph_names)
    for f in (0.5, 1.5):
        env.reset(seed=0, options={"morph": np.full(n, f)})
        lift = u.init_qpos[z] - stock_height
        assert abs(lift) > 0.2
        low, high = u.healthy_z_range
        assert low == pytest.approx(stock_range[0] + lift, abs=1e-12)
        assert high == pytest.approx(stock_range[1] + lift, abs=1e-12)
        # The observed height is the torso's height above the floor, as in v5.
        assert u.data.qpos[z] == pytest.approx(u.data.xpos[1, 2], abs=1e-12)
        # Gymnasium's is_healthy reads the design's range (_healthy_z_range): heights between
        # the design's and the stock bounds are healthy by one range and not by the other.
        between = [(low + stock_range[0]) / 2]
        if np.isfinite(high):
            between.append((high + stock_range[1]) / 2)
        for height in between:
            in_design = low < height < high
            assert in_design != (stock_range[0] < height < stock_range[1])
            qpos = u.data.qpos.copy()
            qpos[z] = height
            u.set_state(qpos, np.zeros(u.model.nv))
            assert u.is_healthy == in_design
        # Standing at rest is healthy.
        env.reset(seed=0)
        for _ in range(5):
            *_, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
            assert not (terminated or truncated)
    env.reset(options={"morph": np.ones(n)})
    assert u.healthy_z_range == stock_range
    custom = gym.make(env_id, morph=np.full(n, 1.5), healthy_z_range=(0.1, 5.0)).unwrapped
    lift = custom.init_qpos[z] - stock_height
    assert custom.healthy_z_range == pytest.approx((0.1 + lift, 5.0 + lift))


# ---------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize("env_id", NEW)
@pytest.mark.parametrize("corner", ["small", "large", "alternating"])
def test_extreme_designs_stay_finite(env_id, corner):
    n = len(gym.make(env_id).unwrapped.morph_names)
    morph = {"small": np.full(n, 0.5), "large": np.full(n, 1.5)}.get(
        corner, np.resize([1.5, 0.5], n)
    )
    random_steps_stay_finite(env_id, morph, 300)


@pytest.mark.parametrize("env_id", NEW)
def test_tracked_frames_show_the_robot(env_id):
    gc.collect()  # free earlier tests' viewers before this test's context exists
    n = len(gym.make(env_id).unwrapped.morph_names)
    env = gym.make(
        env_id,
        morph=np.random.default_rng(0).uniform(0.5, 1.5, n),
        render_mode="rgb_array",
        width=64,
        height=64,
    )
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(100):
        *_, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    u = env.unwrapped
    u.data.qpos[0] += 10.0  # far from where any fixed camera looks
    mujoco.mj_forward(u.model, u.data)
    rgb = env.render().astype(int)
    robot = rgb[..., 0] - rgb[..., 2] > 40  # the robot's tan, not the grey floor or blue sky
    assert robot[16:48, 16:48].sum() > 10
    env.close()
