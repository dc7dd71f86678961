"""The design-space contract of every c2envs env: validation, when a design takes effect,
wrappers, TimeLimit, and one design per sub-env of Gymnasium and SB3 vector envs."""

import copy
import dataclasses
import pickle
import re
import subprocess
import sys
from fractions import Fraction

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium.envs.registration import WrapperSpec
from stable_baselines3 import TD3
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import c2envs
from c2envs.morphology import MorphWrapper
from c2envs.physics import ABSURD, step_problem
from c2envs.vector import design_env_fns, set_morphs

IDS = list(c2envs.ENV_IDS)  # every registered env follows the contract
# Vector envs start worker processes: one MuJoCo env of each kind and the PyBullet one.
VECTOR_IDS = ["C2HalfCheetah-v0", "C2Ant-v0", "C2Quadruped-v0"]
RANGE = re.escape("[0.5, 1.5]")


pytestmark = pytest.mark.usefixtures("in_tmp_dir")  # MuJoCo writes MUJOCO_LOG.TXT


def n_params(env_id: str) -> int:
    return len(gym.make(env_id).unwrapped.morph_names)


def design(env_id: str, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.5, 1.5, n_params(env_id)).round(3)


def assert_refused(env_id: str, bad, *needles: str) -> None:
    """``bad`` is refused at construction, by set_morph, by assignment through the wrapper
    and by reset options, each time with all ``needles`` in the message, and the env keeps
    its design and its episode."""
    with pytest.raises(ValueError) as caught:
        gym.make(env_id, morph=bad)
    for needle in needles:
        assert re.search(needle, str(caught.value)), (needle, str(caught.value))
    env = gym.make(env_id, morph=design(env_id, 1))
    u = env.unwrapped
    n = len(u.morph_names)
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    for attempt in (
        lambda: u.set_morph(bad),
        lambda: setattr(env, "morph", bad),
        lambda: env.reset(options={"morph": bad}),
    ):
        with pytest.raises(ValueError) as caught:
            attempt()
        for needle in needles:
            assert re.search(needle, str(caught.value)), (needle, str(caught.value))
        assert np.array_equal(u.morph, design(env_id, 1))
    after, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert np.array_equal(after[-n:], design(env_id, 1)) and np.isfinite(after).all()
    obs, _ = env.reset(seed=0)
    assert np.array_equal(obs[-n:], design(env_id, 1))


# ---------------------------------------------------------------------------- validation
@pytest.mark.parametrize("env_id", IDS)
def test_designs_of_another_shape_are_refused_not_flattened(env_id):
    n = n_params(env_id)
    shapes = {
        "row": (np.ones((1, n)), rf"shape \(1, {n}\)"),
        "nested list": ([[1.0] * n], rf"shape \(1, {n}\)"),
        "column": (np.ones((n, 1)), rf"shape \({n}, 1\)"),
        "2-D tensor": (th.ones(1, n), rf"shape \(1, {n}\)"),
        "short": ([1.0] * (n - 1), f"length {n - 1}"),
        "long": (np.ones(n + 1), f"length {n + 1}"),
        "scalar": (1.0, "float 1.0"),
        "0-d array": (np.array(1.0), "ndarray"),
        "set": ({1.0}, "set"),
    }
    for bad, needle in shapes.values():
        assert_refused(env_id, bad, needle, RANGE, f"{n} numbers")


@pytest.mark.parametrize("env_id", IDS)
def test_bools_strings_and_bytes_are_refused_as_elements_and_dict_values(env_id):
    n = n_params(env_id)
    name = gym.make(env_id).unwrapped.morph_names[2]
    for bad in (True, False, np.True_, "1.2", b"1.2", np.str_("1.2"), 1 + 0j, None):
        element = [1.0] * n
        element[2] = bad
        needles = (re.escape(repr(name)), re.escape(str(bad)), "not a real number", RANGE)
        assert_refused(env_id, element, *needles)
        assert_refused(env_id, {name: bad}, *needles)
    assert_refused(env_id, {name: [1.2]}, re.escape(repr(name)), "not a real number", RANGE)
    first = re.escape(repr(gym.make(env_id).unwrapped.morph_names[0]))
    for array in (np.ones(n, dtype=bool), th.ones(n, dtype=th.bool)):
        assert_refused(env_id, array, first, "True", "not a real number", RANGE)
    assert_refused(env_id, np.array(["1.0"] * n), first, "'1.0'", "not a real number", RANGE)
    assert_refused(env_id, "1.0" * n, "str", RANGE)
    assert_refused(env_id, b"\x01" * n, "bytes", RANGE)


@pytest.mark.parametrize("env_id", IDS)
def test_real_numbers_arrays_and_tensors_are_accepted(env_id):
    n = n_params(env_id)
    env = gym.make(env_id)
    u = env.unwrapped
    m = design(env_id, 2)
    m32 = m.astype(np.float32).astype(np.float64)  # what a float32 input holds exactly
    grad = th.tensor(m, requires_grad=True)
    accepted = [
        (list(m), m),
        (tuple(m), m),
        (m.astype(np.float32), m32),
        (np.ones(n, dtype=np.int64), np.ones(n)),
        ([1] * n, np.ones(n)),
        ([Fraction(1, 2)] * n, np.full(n, 0.5)),
        (grad, m),
        (grad.float(), m32),
        (list(th.tensor(m, requires_grad=True)), m),  # 0-d tensors that require grad
        ({u.morph_names[1]: th.tensor(1.25, requires_grad=True)}, np.r_[1, 1.25, np.ones(n - 2)]),
        ({u.morph_names[1]: np.float32(0.75)}, np.r_[1, 0.75, np.ones(n - 2)]),
    ]
    for value, expected in accepted:
        u.set_morph(u.default_morph)
        u.set_morph(value)
        pending = u.pending_morph  # None when value is the active design
        assert np.array_equal(u.morph if pending is None else pending, expected), value
        obs, _ = env.reset(seed=0, options={"morph": value})
        assert np.array_equal(obs[-n:], expected) and obs.dtype == np.float64
        assert np.array_equal(u.validate_morph(value), expected)
    assert grad.requires_grad and grad.grad is None  # the caller's tensor is untouched


def test_c2envs_works_without_importing_torch():
    code = (
        "import sys, gymnasium as gym, numpy as np, c2envs, c2envs.vector\n"
        "for env_id in c2envs.ENV_IDS:\n"
        "    env = gym.make(env_id)\n"
        "    n = len(env.unwrapped.morph_names)\n"
        "    env.reset(options={'morph': np.full(n, 1.2)})\n"
        "    assert env.unwrapped.morph_problem([True] * n)\n"
        "assert 'torch' not in sys.modules, 'c2envs imported torch'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


# ---------------------------------------------------------------------------- arguments
@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"frame_skip": -1}, r"frame_skip = -1 is outside the allowed range \[1, inf\)"),
        ({"frame_skip": 0}, r"frame_skip = 0 is outside the allowed range \[1, inf\)"),
        ({"frame_skip": 2.5}, r"frame_skip = 2.5 must be an integer in \[1, inf\)"),
        ({"frame_skip": True}, r"frame_skip = True must be an integer in \[1, inf\)"),
        ({"reset_noise_scale": float("nan")}, r"reset_noise_scale = nan must be a finite number"),
        ({"reset_noise_scale": float("inf")}, r"reset_noise_scale = inf .* in \[0, inf\)"),
        ({"reset_noise_scale": -0.1}, r"reset_noise_scale = -0.1 .* in \[0, inf\)"),
    ],
)
def test_a_bad_frame_skip_or_noise_scale_is_refused_at_construction(env_id, kwargs, message):
    # frame_skip=0 divided by zero, -1 gave a simulator that never advances, a NaN noise scale
    # failed at the first reset with NumPy's OverflowError.
    with pytest.raises(ValueError, match=message):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", IDS)
def test_a_frame_skip_steps_the_simulation_that_many_times(env_id):
    stock, env = gym.make(env_id), gym.make(env_id, frame_skip=np.int64(3))
    default_skip = stock.unwrapped.frame_skip
    assert env.unwrapped.dt == pytest.approx(3 * stock.unwrapped.dt / default_skip)
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert np.isfinite(obs).all()


@pytest.mark.parametrize("env_id", IDS)
def test_reset_options_that_are_no_dict_are_refused_and_the_episode_goes_on(env_id):
    env = gym.make(env_id, max_episode_steps=8)
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(3):
        env.step(zero)
    message = r"reset options = .* must be a dict such as \{'morph': design\} or None, got "
    for bad in ([1, 2], "morph", 3):
        for target in (env, env.unwrapped):  # through the registered wrappers and bare
            with pytest.raises(TypeError, match=message + type(bad).__name__):
                target.reset(options=bad)
    assert env.get_wrapper_attr("_elapsed_steps") == 3  # refused before TimeLimit resets
    truncations = [env.step(zero)[3] for _ in range(5)]
    assert truncations == [False, False, False, False, True]
    env.reset(options={})  # a dict, even empty, and None are fine
    env.reset(options=None)


# ---------------------------------------------------------------------------- TimeLimit
@pytest.mark.parametrize("env_id", IDS)
def test_a_refused_reset_does_not_restart_the_time_limit(env_id):
    n = n_params(env_id)
    env = gym.make(env_id, max_episode_steps=8)
    assert isinstance(env, MorphWrapper)  # outermost, added by the registration
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(5):
        env.step(zero)
    for bad in (np.full(n, 1.6), np.ones((1, n)), [True] * n):
        with pytest.raises(ValueError):
            env.reset(options={"morph": bad})
    assert env.get_wrapper_attr("_elapsed_steps") == 5
    truncations = [env.step(zero)[3] for _ in range(3)]
    assert truncations == [False, False, True]  # at step 8 of the episode, not 3 more later
    # The wrapper is part of the spec: a remade env has it once, and still validates.
    remade = gym.make(env.spec)
    assert isinstance(remade, MorphWrapper)
    assert not isinstance(remade.env, MorphWrapper)
    obs, _ = remade.reset(options={"morph": np.full(n, 0.8)})
    assert np.array_equal(obs[-n:], np.full(n, 0.8))


def test_a_spec_recorded_with_the_old_wrapper_name_still_makes():
    # Env specs recorded before the rename (a Minari dataset's) name MorphOptionsChecker.
    spec = gym.spec("C2Hopper-v0")
    old = dataclasses.replace(
        spec,
        additional_wrappers=(
            WrapperSpec("MorphOptionsChecker", "c2envs.morphology:MorphOptionsChecker", {}),
        ),
    )
    env = gym.make(old, morph=[1.2, 1.0, 0.8])
    assert isinstance(env, MorphWrapper)
    assert np.array_equal(env.reset(seed=0)[0][-3:], [1.2, 1.0, 0.8])


# ---------------------------------------------------------------------------- set_morph
@pytest.mark.parametrize("env_id", IDS)
def test_set_morph_mid_episode_takes_effect_at_the_next_reset(env_id):
    n = n_params(env_id)
    new = design(env_id, 3)
    changed, unchanged = gym.make(env_id), gym.make(env_id)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (10, *changed.action_space.shape)).astype(np.float32)
    for env in (changed, unchanged):
        env.reset(seed=3)
        for a in actions[:5]:
            env.step(a)
    model = getattr(changed.unwrapped, "model", None)
    changed.unwrapped.set_morph(new)
    # Pending until the next reset; morph (and get_wrapper_attr) report the active body.
    assert np.array_equal(changed.unwrapped.pending_morph, new)
    assert np.array_equal(changed.get_wrapper_attr("pending_morph"), new)
    assert np.array_equal(changed.unwrapped.morph, np.ones(n))
    assert np.array_equal(changed.get_wrapper_attr("morph"), np.ones(n))
    assert changed.unwrapped.morph_dict() == dict.fromkeys(changed.unwrapped.morph_names, 1.0)
    # The episode goes on with the old body, and its observations say so.
    for a in actions[5:]:
        a_step, b_step = changed.step(a), unchanged.step(a)
        assert np.array_equal(a_step[0], b_step[0]) and a_step[1:4] == b_step[1:4]
    assert np.array_equal(a_step[0][-n:], np.ones(n))
    if model is not None:
        assert changed.unwrapped.model is model
    # The next reset builds it: the same start as an env made with the design.
    obs, _ = changed.reset(seed=4)
    assert np.array_equal(changed.unwrapped.morph, new) and changed.unwrapped.pending_morph is None
    made = gym.make(env_id, morph=new)
    assert np.array_equal(obs, made.reset(seed=4)[0])
    assert np.array_equal(changed.step(actions[0])[0], made.step(actions[0])[0])


@pytest.mark.parametrize("env_id", IDS)
def test_a_set_design_is_what_copies_and_export_carry(env_id, tmp_path):
    n = n_params(env_id)
    new = design(env_id, 4)
    u = gym.make(env_id).unwrapped
    u.reset(seed=0)
    u.set_morph(new)  # not built yet
    for clone in (copy.deepcopy(u), pickle.loads(pickle.dumps(u))):
        assert np.array_equal(clone.morph, new)
        assert np.array_equal(clone.reset(seed=0)[0][-n:], new)
        clone.close()
    report = u.export_design(tmp_path / "set")
    reference = gym.make(env_id, morph=new).unwrapped.export_design(tmp_path / "made")
    assert report["morph"] == dict(zip(u.morph_names, new, strict=True))
    assert (tmp_path / "set").read_bytes() == (tmp_path / "made").read_bytes()
    assert {k: v for k, v in report.items() if k != "path"} == {
        k: v for k, v in reference.items() if k != "path"
    }

    # Setting the built design back cancels a pending change.
    u.reset(seed=0)
    model = getattr(u, "model", None)
    u.set_morph(np.ones(n))
    u.set_morph(new)
    assert np.array_equal(u.reset(seed=0)[0][-n:], new)
    if model is not None:
        assert u.model is model  # no rebuild


# ---------------------------------------------------------------------------- wrappers
@pytest.mark.parametrize("env_id", IDS)
def test_assigning_morph_on_a_wrapper_sets_the_env_design(env_id):
    n = n_params(env_id)
    env = gym.make(env_id)
    assert isinstance(env, MorphWrapper)  # outermost, added by the registration
    env.morph = np.full(n, 0.9)
    assert np.array_equal(env.unwrapped.pending_morph, np.full(n, 0.9))
    assert np.array_equal(env.morph, np.ones(n))  # active until the next reset
    assert "morph" not in vars(env) and "morph" not in vars(env.env)
    assert np.array_equal(env.reset(seed=0)[0][-n:], np.full(n, 0.9))
    assert np.array_equal(env.morph, np.full(n, 0.9)) and env.pending_morph is None
    # Gymnasium's documented way through any wrapper, e.g. SB3's Monitor.
    monitored = Monitor(env)
    assert monitored.set_wrapper_attr("morph", np.full(n, 1.1))
    assert "morph" not in vars(monitored)
    assert np.array_equal(monitored.get_wrapper_attr("pending_morph"), np.full(n, 1.1))
    assert np.array_equal(monitored.reset(seed=0)[0][-n:], np.full(n, 1.1))
    with pytest.raises(TypeError, match="MorphWrapper wraps a c2envs env"):
        MorphWrapper(gym.make("CartPole-v1"))


def test_importing_c2envs_patches_no_gymnasium_class():
    code = (
        "import gymnasium as gym\n"
        "classes = (gym.Wrapper, gym.Env, gym.ObservationWrapper, gym.ActionWrapper)\n"
        "before = [dict(vars(c)) for c in classes]\n"
        "import c2envs, c2envs.vector\n"
        "assert [dict(vars(c)) for c in classes] == before, 'c2envs changed a gymnasium class'\n"
        "assert '__setattr__' not in vars(gym.Wrapper)\n"
        "other = gym.make('CartPole-v1')\n"
        "other.morph = 3\n"
        "assert vars(other)['morph'] == 3\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------------------- vector envs
@pytest.mark.parametrize("env_id", VECTOR_IDS)
@pytest.mark.parametrize("mode", ["sync", "async"])
def test_set_morphs_on_gymnasium_vector_envs_is_all_or_nothing(env_id, mode):
    n = n_params(env_id)
    designs = np.stack([design(env_id, 5), design(env_id, 6)])
    envs = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.make_vec(env_id, num_envs=2, vectorization_mode=mode, max_episode_steps=4)
    )
    set_morphs(envs, designs)
    obs, _ = envs.reset(seed=0)
    assert np.array_equal(obs[:, -n:], designs)
    zero = np.zeros(envs.action_space.shape, dtype=np.float32)
    for _ in range(6):  # through an autoreset
        obs, *_ = envs.step(zero)
    assert np.array_equal(obs[:, -n:], designs)

    bad = np.full(n, 1.6)
    with pytest.raises(ValueError, match="sub-env 1: .*1.6.*no sub-env was changed"):
        set_morphs(envs, [np.ones(n), bad])
    with pytest.raises(ValueError, match="one design .* per sub-env"):
        set_morphs(envs, [np.ones(n)])
    assert np.array_equal(np.stack(envs.unwrapped.get_attr("morph")), designs)
    set_morphs(envs, [None, np.ones(n)])
    obs, _ = envs.reset(seed=0)
    assert np.array_equal(obs[:, -n:], np.stack([designs[0], np.ones(n)]))
    envs.close()


def sb3_vec_env(env_id: str, vec_env_cls: type, **kwargs):
    # Subprocess workers import c2envs through the id's module prefix. MorphWrapper outermost
    # (outside SB3's Monitor) is what SB3's set_attr("morph", ...) assigns on.
    return make_vec_env(
        f"c2envs:{env_id}", n_envs=2, vec_env_cls=vec_env_cls, wrapper_class=MorphWrapper,
        **kwargs,
    )  # fmt: skip


@pytest.mark.parametrize("env_id", VECTOR_IDS)
@pytest.mark.parametrize("vec_env_cls", [DummyVecEnv, SubprocVecEnv])
def test_sb3_vec_envs_set_attr_and_set_morphs(env_id, vec_env_cls):
    n = n_params(env_id)
    v = sb3_vec_env(env_id, vec_env_cls)
    # The snippet of issue 14: no longer lands on the Monitor wrapper, unread.
    v.set_attr("morph", [1.4] * n, indices=[1])
    assert np.array_equal(v.get_attr("morph", indices=[1])[0], np.ones(n))  # active until reset
    assert np.array_equal(v.get_attr("pending_morph", indices=[1])[0], np.full(n, 1.4))
    obs = v.reset()
    assert np.array_equal(obs[:, -n:], np.stack([np.ones(n), np.full(n, 1.4)]))
    assert np.array_equal(np.stack(v.get_attr("morph")), obs[:, -n:])

    designs = np.stack([design(env_id, 7), design(env_id, 8)])
    with pytest.raises(ValueError, match=r"sub-env 0: .*\[0.5, 1.5\].*no sub-env was changed"):
        set_morphs(v, [[True] * n, designs[1]])
    set_morphs(VecNormalize(v), designs)  # through a VecEnvWrapper; the workers survived
    obs = v.reset()
    assert np.array_equal(obs[:, -n:], designs)
    assert np.array_equal(np.stack(v.env_method("get_wrapper_attr", "morph")), designs)
    v.close()


@pytest.mark.parametrize("env_id", VECTOR_IDS)
def test_design_env_fns_build_each_sub_env_on_its_design(env_id):
    n = n_params(env_id)
    designs = np.stack([design(env_id, 9), design(env_id, 10)])
    fns = design_env_fns(env_id, designs, wrappers=[Monitor], max_episode_steps=3)
    for vec in (gym.vector.SyncVectorEnv(fns), gym.vector.AsyncVectorEnv(fns)):
        obs, _ = vec.reset(seed=0)
        assert np.array_equal(obs[:, -n:], designs)
        vec.close()
    for vec in (DummyVecEnv(fns), SubprocVecEnv(fns)):
        assert vec.env_is_wrapped(Monitor) == [True, True]
        assert np.array_equal(vec.reset()[:, -n:], designs)
        for _ in range(4):  # through an autoreset
            obs, *_ = vec.step(np.zeros((2, *vec.action_space.shape), dtype=np.float32))
        assert np.array_equal(obs[:, -n:], designs)
        vec.close()
    partial = {gym.make(env_id).unwrapped.morph_names[0]: 0.7}
    fns = design_env_fns(env_id, [partial, designs[0]])
    assert np.array_equal(fns[0]().unwrapped.morph, np.r_[0.7, np.ones(n - 1)])
    with pytest.raises(ValueError, match=r"design 1: .*'1.2'.*\[0.5, 1.5\]"):
        design_env_fns(env_id, [designs[0], ["1.2"] * n])


@pytest.mark.parametrize("outer", [None, gym.wrappers.RecordEpisodeStatistics])
def test_on_sb3s_bare_monitor_set_attr_fails_loudly_and_env_method_works(outer):
    # Without MorphWrapper outermost, SB3's set_attr creates an attribute on the Monitor (or
    # on any wrapper outside it); the next reset refuses it, removes it, and the env goes on.
    v = make_vec_env(
        "C2HalfCheetah-v0", n_envs=2, env_kwargs={"max_episode_steps": 5}, wrapper_class=outer
    )
    v.set_attr("morph", [1.4] * 6, indices=[0])
    name = (outer or Monitor).__name__
    with pytest.raises(ValueError, match=rf"morph was assigned on the wrapper {name}.*unchanged"):
        v.reset()
    assert np.array_equal(v.reset()[0, -6:], np.ones(6))  # usable, on the stock body
    v.env_method("set_morph", [1.3] * 6, indices=[0])
    set_morphs(v, [None, [0.7] * 6])
    assert np.array_equal(v.reset()[:, -6:], np.array([[1.3] * 6, [0.7] * 6]))
    v.close()
    # Gymnasium's set_wrapper_attr descends to the MorphWrapper: no stray attribute to refuse.
    env = gym.wrappers.RecordEpisodeStatistics(gym.make("C2HalfCheetah-v0"))
    env.set_wrapper_attr("morph", [1.2] * 6)
    assert np.array_equal(env.reset(seed=0)[0][-6:], np.full(6, 1.2))


def test_sb3_td3_trains_each_sub_env_on_its_own_design():
    designs = np.array([[0.7] * 6, [1.4] * 6])
    v = make_vec_env(
        "C2HalfCheetah-v0", n_envs=2, seed=0, env_kwargs={"max_episode_steps": 60},
        wrapper_class=MorphWrapper,
    )  # fmt: skip
    set_morphs(v, [designs[0], None])
    v.set_attr("morph", designs[1], indices=[1])
    assert np.array_equal(v.reset()[:, -6:], designs)
    model = TD3(
        "MlpPolicy", v, learning_starts=100, batch_size=32, buffer_size=1000, seed=0,
        policy_kwargs={"net_arch": [32, 32]},
    )  # fmt: skip
    model.learn(200)
    buffer = model.replay_buffer
    assert buffer.pos == 100  # 200 steps over 2 sub-envs, through autoresets at 60 steps
    for stored in (buffer.observations, buffer.next_observations):
        assert np.array_equal(stored[: buffer.pos, :, -6:], np.broadcast_to(designs, (100, 2, 6)))
    assert np.array_equal(model._last_obs[:, -6:], designs)
    assert np.array_equal(np.stack(v.get_attr("morph")), designs)
    assert np.array_equal(np.stack(v.env_method("get_wrapper_attr", "morph")), designs)


# ---------------------------------------------------------------------------- physics errors
@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("value", [1e30, -1e30, 1e12])
def test_a_huge_action_never_returns_an_absurd_step(env_id, value):
    env = gym.make(env_id)
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.full(env.action_space.shape, value))
    if "physics_error" in info:
        assert truncated and not terminated and reward == 0.0
    assert np.isfinite(obs).all() and np.abs(obs).max() <= ABSURD
    assert np.isfinite(reward) and abs(reward) <= ABSURD
    if env_id == "C2Humanoid-v0":  # a control cost of 0.1 * 17 * 1e60 (issue 27)
        assert "physics_error" in info and "reward" in info["physics_error"]


def test_the_physics_error_rule():
    assert step_problem(np.ones(3), 1.0) is None
    assert step_problem(np.r_[1.0, -ABSURD], -ABSURD) is None  # the bound itself is sane
    assert step_problem(np.full(4, 0.9 * ABSURD), 0.0) is None  # each value within the bound
    assert "non-finite observation at indices [1]" in step_problem([0.0, np.nan], 0.0)
    assert "observation[2] = 2e+10" in step_problem([0.0, 1.0, 2e10], 0.0)
    assert "reward -1.7e+60" in step_problem(np.ones(3), -1.7e60)
    assert "non-finite reward inf" in step_problem(np.ones(3), float("inf"))
