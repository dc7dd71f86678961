"""Declarative design spaces: the spec's form, its check against a model, make_morph_env and
register_morph_env on a v5 class and on an MJCF file, and the README's "Your own robot"."""

import copy
import os
import pickle
import textwrap
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.envs.mujoco.hopper_v5 import HopperEnv
from gymnasium.envs.mujoco.inverted_double_pendulum_v5 import InvertedDoublePendulumEnv
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import c2envs
from c2envs import (
    MorphSpec,
    MorphSpecError,
    ant,
    half_cheetah,
    hopper,
    humanoid,
    load_morph_spec,
    make_morph_env,
    swimmer,
    walker2d,
)
from c2envs.morphology import MorphWrapper

# The README's "Your own robot" section shows exactly this code.
YOUR_OWN_ROBOT = '''
import pathlib
import tempfile

import gymnasium as gym

import c2envs

# A planar crawler: a box body on two capsule legs, driven at the hips.
CRAWLER_XML = """
<mujoco model="crawler">
  <option timestep="0.005"/>
  <worldbody>
    <light pos="0 0 3"/>
    <geom name="floor" type="plane" size="20 20 0.1"/>
    <body name="torso" pos="0 0 0.25">
      <joint name="rootx" type="slide" axis="1 0 0"/>
      <joint name="rootz" type="slide" axis="0 0 1"/>
      <joint name="rooty" type="hinge" axis="0 1 0"/>
      <geom name="torso" type="box" size="0.2 0.06 0.04" rgba="0.8 0.6 0.4 1"/>
      <body name="front_leg" pos="0.2 0 0">
        <joint name="front_hip" type="hinge" axis="0 1 0" range="-60 60"/>
        <geom name="front_leg" type="capsule" fromto="0 0 0 0 0 -0.2" size="0.03"/>
      </body>
      <body name="back_leg" pos="-0.2 0 0">
        <joint name="back_hip" type="hinge" axis="0 1 0" range="-60 60"/>
        <geom name="back_leg" type="capsule" fromto="0 0 0 0 0 -0.2" size="0.03"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="front_hip" gear="10" ctrlrange="-1 1"/>
    <motor joint="back_hip" gear="10" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
"""
xml_path = pathlib.Path(tempfile.mkdtemp()) / "crawler.xml"
xml_path.write_text(CRAWLER_XML)

# Three design parameters; the back leg's length is tied to the front leg's.
SPEC = {
    "body_length": {  # the box along its x axis; the legs move with its ends
        "boxes": [{"geom": "torso", "axis": "x"}],
        "bodies": ["front_leg", "back_leg"],
        "bounds": [0.7, 1.3],
    },
    "leg_length": {"capsules": ["front_leg"]},  # about the hip, radius kept
    "back_leg_length": {"tie": "leg_length", "capsules": ["back_leg"]},
    "leg_radius": {"radii": ["front_leg", "back_leg"], "bounds": [0.5, 2.0]},
}
c2envs.register_morph_env("Crawler-v0", xml_path, SPEC, max_episode_steps=500)

env = gym.make("Crawler-v0", morph={"leg_length": 1.4})
print(env.unwrapped.morph_names)  # ('body_length', 'leg_length', 'leg_radius')
obs, info = env.reset(seed=0, options={"morph": {"body_length": 1.2}})
print(obs[-3:])  # the design ends the observation: [1.2 1.4 1. ]
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
'''

# The same design space as TOML, as the README shows it.
CRAWLER_TOML = """
[body_length]
boxes = [{geom = "torso", axis = "x"}]
bodies = ["front_leg", "back_leg"]
bounds = [0.7, 1.3]

[leg_length]
capsules = ["front_leg"]

[back_leg_length]
tie = "leg_length"
capsules = ["back_leg"]

[leg_radius]
radii = ["front_leg", "back_leg"]
bounds = [0.5, 2.0]
"""


# The tests register the same ids more than once, on purpose.
pytestmark = [
    pytest.mark.filterwarnings("ignore:.*Overriding environment"),
    pytest.mark.usefixtures("in_tmp_dir"),  # MUJOCO_LOG.TXT
]


@pytest.fixture
def crawler(capsys) -> dict:
    """The README snippet, run: its namespace (it registers Crawler-v0) and what it printed."""
    namespace: dict = {}
    exec(compile(YOUR_OWN_ROBOT, "README: Your own robot", "exec"), namespace)
    namespace["printed"] = capsys.readouterr().out.splitlines()
    return namespace


def check_envs(env: gym.Env) -> None:
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity")  # unbounded observations
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped)


# ---------------------------------------------------------------------------- the README
def test_your_own_robot_runs_and_follows_the_contract(crawler):
    assert crawler["printed"] == ["('body_length', 'leg_length', 'leg_radius')", "[1.2 1.4 1. ]"]
    env = crawler["env"]
    u = env.unwrapped
    assert np.array_equal(u.morph_space.low, [0.7, 0.5, 0.5])
    assert np.array_equal(u.morph_space.high, [1.3, 1.5, 2.0])
    assert u.observation_structure == {"qpos": 4, "qvel": 5, "morph": 3}  # no rootx
    assert env.spec.max_episode_steps == 500
    assert isinstance(env, MorphWrapper)  # as for the built-in ids
    model, stock = u.model, gym.make("Crawler-v0").unwrapped.model
    torso, front, back = (model.geom(n).id for n in ("torso", "front_leg", "back_leg"))
    # body_length 1.2: the box is longer along x, the legs sit at its new ends.
    assert model.geom_size[torso, 0] == pytest.approx(0.24)
    assert model.geom_size[torso, 1:].tolist() == stock.geom_size[torso, 1:].tolist()
    np.testing.assert_allclose(model.body_pos[[2, 3], 0], [0.24, -0.24])
    # leg_length 1.4 drives both legs (the tie); the radius stays.
    for leg in (front, back):
        assert model.geom_size[leg, 1] == pytest.approx(1.4 * stock.geom_size[leg, 1])
        assert model.geom_size[leg, 0] == stock.geom_size[leg, 0]
    # Longer legs start higher: the feet start as high above the floor as the stock ones.
    assert model.body_pos[1, 2] == pytest.approx(0.25 + 0.4 * 0.2)
    for design in (None, {"body_length": 0.8, "leg_length": 0.6, "leg_radius": 1.8}):
        check_envs(gym.make("Crawler-v0", morph=design))
    camera = gym.make("Crawler-v0", render_mode="rgb_array", width=48, height=48)
    camera.reset(seed=0)
    rgb = camera.render().astype(int)
    assert (rgb[12:36, 12:36, 0] - rgb[12:36, 12:36, 2] > 40).sum() > 10  # the tan body
    camera.close()
    obs, *_ = env.step(np.full(2, np.inf))
    assert "physics_error" in env.step(np.full(2, np.nan))[4]
    with pytest.raises(ValueError, match=r"body_length.*\[0\.7, 1\.3\]"):
        env.reset(options={"morph": {"body_length": 1.4}})


def test_the_readme_toml_is_the_readme_dict(crawler):
    assert MorphSpec.from_toml(CRAWLER_TOML) == MorphSpec.from_dict(crawler["SPEC"])
    path = crawler["xml_path"].with_suffix(".toml")
    path.write_text(CRAWLER_TOML)
    env = make_morph_env(crawler["xml_path"], str(path), morph=[1.2, 1.4, 1.0])
    built = gym.make("Crawler-v0", morph=[1.2, 1.4, 1.0]).unwrapped.model
    assert np.array_equal(env.model.geom_size, built.geom_size)


# ---------------------------------------------------------------------------- builtin specs
BUILTIN = {
    "C2HalfCheetah-v0": half_cheetah.SPEC,
    "C2Ant-v0": ant.SPEC,
    "C2Hopper-v0": hopper.SPEC,
    "C2Walker2d-v0": walker2d.SPEC,
    "C2Swimmer-v0": swimmer.SPEC,
    "C2Humanoid-v0": humanoid.SPEC,
}


@pytest.mark.parametrize("env_id", BUILTIN)
def test_builtin_specs_round_trip_and_rebuild_the_envs(env_id):
    spec = BUILTIN[env_id]
    assert MorphSpec.from_dict(spec.to_dict()) == spec
    env = gym.make(env_id)
    assert env.unwrapped.morph_names == spec.names
    base = type(env.unwrapped).__mro__[3]  # the v5 class, after the two mixins
    m = np.random.default_rng(0).uniform(0.5, 1.5, len(spec.names))
    made = make_morph_env(base, spec.to_dict(), morph=m)
    env.reset(seed=0, options={"morph": m})
    for name in ("geom_size", "geom_pos", "body_pos", "body_mass", "qpos0"):
        assert np.array_equal(getattr(made.model, name), getattr(env.unwrapped.model, name))


def test_make_morph_env_on_a_v5_class_follows_the_contract():
    spec = {"leg": {"capsules": ["leg_geom"], "joints": ["foot_joint"], "bounds": [0.8, 1.2]}}
    env = make_morph_env(HopperEnv, spec, morph=[1.1], ctrl_cost_weight=0.0)
    assert env.morph_names == ("leg",) and env._ctrl_cost_weight == 0.0
    obs, _ = env.reset(seed=0)
    assert obs[-1] == 1.1 and obs.shape == (12,)
    assert type(env) is type(make_morph_env(HopperEnv, spec))  # one class per robot
    # Copies and pickles keep the design, though the class was made at run time.
    for clone in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        assert clone.morph.tolist() == [1.1] and clone._ctrl_cost_weight == 0.0
    env.morph = [0.9]
    assert pickle.loads(pickle.dumps(env)).morph.tolist() == [0.9]
    c2envs.register_morph_env("TestHopperLeg-v0", HopperEnv, spec, max_episode_steps=50)
    for design in (None, [0.85]):
        check_envs(gym.make("TestHopperLeg-v0", morph=design))
    with pytest.raises(TypeError, match="MujocoEnv"):
        make_morph_env(dict, spec)


REACHER_SPEC = {
    "upper_arm": {"capsules": ["link0"], "bodies": ["body1"]},
    "forearm": {"capsules": ["link1"], "bodies": ["fingertip"]},
}
PENDULUM_SPEC = {
    "pole": {"capsules": ["cpole"], "bodies": ["pole2"]},
    "pole2": {"capsules": ["cpole2"]},
}


@pytest.mark.parametrize(
    ("base", "spec", "n_phys"),
    [(ReacherEnv, REACHER_SPEC, 10), (InvertedDoublePendulumEnv, PENDULUM_SPEC, 9)],
)
def test_gymnasium_classes_without_an_observation_structure_are_supported(base, spec, n_phys):
    env_id = f"Test{base.__name__}-v0"
    c2envs.register_morph_env(env_id, base, spec, max_episode_steps=20)
    env = gym.make(env_id, morph=[1.3, 0.7])
    u = env.unwrapped
    assert u.observation_structure == {"observation": n_phys, "morph": 2}
    obs, _ = env.reset(seed=0)
    assert obs.shape == (n_phys + 2,) and obs[-2:].tolist() == [1.3, 0.7]
    stock, scaled = base().model, u.model
    link = u.segment_geoms()["upper_arm" if base is ReacherEnv else "pole"]
    assert scaled.geom_size[link, 1] == pytest.approx(1.3 * stock.geom_size[link, 1])
    for design in (None, [0.6, 1.4]):
        check_envs(gym.make(env_id, morph=design))


def test_a_class_the_contract_cannot_use_is_refused_at_registration():
    class NoObservation(MujocoEnv):  # a MujocoEnv without _get_obs: nothing to append to
        def step(self, action):
            raise NotImplementedError

    with pytest.raises(
        TypeError, match=r"^base must be an MJCF path or a gymnasium MujocoEnv .*_get_obs"
    ):
        c2envs.register_morph_env("TestNoObservation-v0", NoObservation, REACHER_SPEC)
    assert "TestNoObservation-v0" not in gym.registry


# ---------------------------------------------------------------------------- bad specs
@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"leg": {"capsule": ["leg_geom"]}}, r"'leg': unknown key\(s\) \['capsule'\]"),
        ({"leg": {"capsules": "leg_geom"}}, r"'leg': 'capsules' must be a list"),
        ({"leg": {"capsules": [3]}}, r"'leg': 'capsules' lists geom names"),
        ({"leg": {}}, r"'leg': scales nothing"),
        ({"leg": {"capsules": ["leg_geom"], "bounds": [0.0, 1.5]}}, r"'leg': bounds .*\(0, inf\)"),
        ({"leg": {"capsules": ["leg_geom"], "bounds": [-1, 2]}}, r"'leg': bounds"),
        ({"leg": {"capsules": ["leg_geom"], "bounds": [0.5, float("inf")]}}, r"'leg': bounds"),
        ({"leg": {"capsules": ["leg_geom"], "bounds": [1.1, 1.5]}}, r"'leg': .*contain 1"),
        ({"leg": {"capsules": ["leg_geom"], "bounds": [0.5]}}, r"'leg': 'bounds' must be"),
        ({"leg": {"capsules": ["leg_geom"], "bounds": [True, 2]}}, r"'leg': 'bounds' must be"),
        (
            {"leg": {"capsules": ["leg_geom"]}, "foot": {"tie": "legg", "capsules": ["foot_geom"]}},
            r"'foot': tie to unknown parameter 'legg'; ties name one of the parameters \['leg'\]",
        ),
        (
            {
                "leg": {"capsules": ["leg_geom"]},
                "foot": {"tie": "leg", "capsules": ["foot_geom"]},
                "thigh": {"tie": "foot", "capsules": ["thigh_geom"]},
            },
            r"'thigh': tie to the tied entry 'foot'",
        ),
        (
            {"leg": {"capsules": ["leg_geom"]}, "foot": {"tie": "leg", "bounds": [0.5, 1.5]}},
            r"'foot': a tied entry takes the bounds of 'leg'",
        ),
        ({"leg": {"boxes": [{"geom": "leg_geom"}]}}, r"'leg': 'boxes' lists"),
        ({"leg": {"capsules": [{"body": "leg", "index": -1}]}}, r"'leg': 'capsules'"),
    ],
)
def test_bad_spec_forms_are_refused_naming_the_entry(spec, message):
    with pytest.raises(MorphSpecError, match=message):
        load_morph_spec(spec)
    with pytest.raises(ValueError, match=message):  # MorphSpecError is a ValueError
        c2envs.register_morph_env("TestBad-v0", HopperEnv, spec)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ({"leg": {"capsules": ["leg_gem"]}}, r"'leg': unknown geom 'leg_gem' in hopper.xml"),
        ({"leg": {"capsules": ["leg_geom"], "bodies": ["foo"]}}, r"'leg': unknown body 'foo'"),
        ({"leg": {"capsules": ["leg_geom"], "joints": ["knee"]}}, r"'leg': unknown joint 'knee'"),
        (
            {"floor": {"capsules": ["floor"]}},
            r"'floor': geom 'floor' is a plane, but 'capsules' takes capsule or cylinder geoms",
        ),
        (
            {"leg": {"boxes": [{"geom": "leg_geom", "axis": "z"}]}},
            r"'leg': geom 'leg_geom' is a capsule, but 'boxes' takes box geoms",
        ),
        ({"leg": {"radii": ["floor"]}}, r"'leg': geom 'floor' is a plane, but 'radii' takes"),
        ({"leg": {"capsules": [{"body": "leg", "index": 1}]}}, r"'leg': body 'leg' has 1 geom"),
        (
            {"leg": {"capsules": ["leg_geom"], "bodies": ["torso"]}},
            r"'leg': body 'torso' is a root",
        ),
        (
            {"leg": {"capsules": ["leg_geom"]}, "shin": {"capsules": [{"body": "leg"}]}},
            r"'shin': the position of geom 'leg_geom' is already scaled by entry 'leg'",
        ),
        (
            {
                "leg": {"capsules": ["leg_geom"], "bodies": ["foot"]},
                "x": {"joints": ["foot_joint"]},
            },
            r"'x': the position of body 'foot' is already scaled by entry 'leg'",
        ),
    ],
)
def test_spec_entries_a_model_lacks_are_refused_at_construction(spec, message):
    with pytest.raises(ValueError, match=message):
        make_morph_env(HopperEnv, spec)
    c2envs.register_morph_env("TestBadNames-v0", HopperEnv, spec)
    with pytest.raises(ValueError, match=message):
        gym.make("TestBadNames-v0")


def test_unnamed_geoms_and_cylinders(tmp_path):
    xml = textwrap.dedent(
        """
        <mujoco>
          <worldbody>
            <geom type="plane" size="5 5 0.1"/>
            <body name="base" pos="0 0 0.5">
              <joint name="slide" type="slide" axis="1 0 0"/>
              <geom type="cylinder" fromto="0 0 0 0 0 -0.3" size="0.05"/>
              <geom type="sphere" pos="0 0 -0.3" size="0.06"/>
            </body>
          </worldbody>
          <actuator><motor joint="slide" ctrlrange="-1 1"/></actuator>
        </mujoco>
        """
    )
    path = tmp_path / "pole.xml"
    path.write_text(xml)
    spec = {"pole": {"capsules": [{"body": "base"}], "geoms": [{"body": "base", "index": 1}]}}
    env = make_morph_env(path, spec, morph=[1.5])
    np.testing.assert_allclose(env.model.geom_size[1, :2], [0.05, 0.225])
    np.testing.assert_allclose(env.model.geom_pos[2], [0, 0, -0.45])
    # The lowest point (the sphere's bottom) starts where the stock one does.
    data = mujoco.MjData(env.model)
    mujoco.mj_kinematics(env.model, data)
    assert data.geom_xpos[2, 2] - 0.06 == pytest.approx(0.5 - 0.3 - 0.06)
