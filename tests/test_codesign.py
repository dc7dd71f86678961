"""The co-design loop end to end: runs, resume after kill -9, surrogate ranking, errors."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import optuna
import pytest
import torch as th
from budgets import TINY, tiny_config
from gymnasium import spaces

import c2envs  # noqa: F401
from c2algos import TD3BC
from c2algos.codesign import (
    METHODS,
    ConcurrentTrainer,
    MethodSpec,
    QSurrogate,
    get_method,
    register_method,
)
from c2bench import CoDesignRun, RunDirectory, RunSettings, run_codesign
from c2bench.cli import main as c2_main
from c2envs import MorphologyMixin


def read_designs(run_dir):
    return RunDirectory(run_dir).read_designs()


def check_run_directory(run_dir, config):
    designs = read_designs(run_dir)
    assert [d["iteration"] for d in designs] == list(range(config.design_iterations))
    assert designs[0]["source"] == "initial" and designs[0]["surrogate"] is None
    env = gym.make(config.env_id)
    space, names = env.unwrapped.morph_space, env.unwrapped.morph_names
    for d in designs:
        assert set(d) >= {"iteration", "morph", "source", "surrogate", "eval_return", "wall_time_s"}
        vec = np.array([d["morph"][n] for n in names])
        assert np.all(vec >= space.low) and np.all(vec <= space.high)
        assert np.isfinite(d["eval_return"]) and d["wall_time_s"] > 0
        assert set(d["timing_s"]) >= {
            "env_steps",
            "individual_updates",
            "population_updates",
            "surrogate_and_search",
            "checkpointing",
            "rollout_inference",
            "rollout_physics",
        }
        # The action choice and the env steps are parts of the rollouts' time.
        timing = d["timing_s"]
        assert timing["rollout_inference"] > 0 and timing["rollout_physics"] > 0
        assert timing["rollout_inference"] + timing["rollout_physics"] <= timing["env_steps"]
    rundir = RunDirectory(run_dir)
    summary = rundir.read_summary()
    assert summary["status"] == "complete"
    assert summary["best"]["eval_return"] == max(d["eval_return"] for d in designs)
    # The config's fields beside the app's labels (a bare config: profile "custom").
    assert rundir.read_config() == RunSettings(config).to_dict()
    assert RunSettings.from_saved(rundir.read_config()) == RunSettings(config, "custom")
    for name in (
        "eval_return.png",
        "best_individual.zip",
        "episodes.csv",
        summary["best_design_file"],
        "checkpoints/state.pt",
    ):
        assert (run_dir / name).stat().st_size > 0, name
    # The co-design history is a study of every run; Optuna-driven searches add one study per
    # optimised iteration.
    studies = optuna.study.get_all_study_names(rundir.study_storage())
    searched = [d for d in designs if d["source"] == "optimized"]
    assert "codesign-history" in studies
    assert len(studies) == 1 + (len(searched) if get_method(config.method).search == "bo" else 0)
    assert (run_dir / "eval_return.png").read_bytes()[:4] == b"\x89PNG"
    rows = rundir.read_episodes()
    n_initial = config.n_initial_designs
    expected = (
        n_initial * config.initial_episodes
        + (config.design_iterations - n_initial) * config.episodes_per_design
    )
    assert len(rows) == expected
    for d in designs:
        assert len(d["eval_seeds"]) == config.eval_episodes
    return designs, summary


def check_run_directory_after(tmp_path, config):
    run_codesign(config, tmp_path / "run", progress=False)
    return check_run_directory(tmp_path / "run", config)


@pytest.mark.parametrize("env_id", ["C2HalfCheetah-v0", "C2Ant-v0", "C2Quadruped-v0"])
def test_c2_runs_end_to_end_on_each_env(tmp_path, env_id):
    config = tiny_config(env_id)
    designs, summary = check_run_directory_after(tmp_path, config)
    assert designs[-1]["source"] == "optimized"
    assert designs[-1]["surrogate"] is not None
    assert summary["individual_class"] == "AdaptiveBCTD3"


@pytest.mark.parametrize(
    ("method", "source", "individual"),
    [
        ("coadapt_tb", "optimized", "TD3"),
        ("coadapt_sp", "optimized", "SAC"),
        ("random", "random", "AdaptiveBCTD3"),
    ],
)
def test_baselines_run_end_to_end(tmp_path, method, source, individual):
    # The first 2 episodes per design are collected by the population, untrained (every
    # method with a population, as in the official codes).
    config = tiny_config(
        method=method, initial_episodes=4, episodes_per_design=4, pop_warmup_episodes=2
    )
    designs, summary = check_run_directory_after(tmp_path, config)
    assert [d["source"] for d in designs[1:]] == [source, source]
    assert summary["individual_class"] == individual
    updates = (tmp_path / "run" / "logs" / "session-0" / "individual" / "progress.csv").read_text()
    assert len(updates.splitlines()) - 1 == 3 * 4 - 3 * 2  # one log row per trained episode
    collectors = [r["collector"] for r in RunDirectory(tmp_path / "run").read_episodes()]
    assert collectors == (["population"] * 2 + ["individual"] * 2) * 3


@pytest.mark.parametrize(
    "method",
    ["c2_pop_bcq", "c2_pop_td3", "c2_no_copy", "c2_direct_copy", "c2_fixed_bc", "c2_single"],
)
def test_ablations_run_end_to_end(tmp_path, method):
    config = tiny_config(method=method, design_iterations=2)
    designs, _ = check_run_directory_after(tmp_path, config)
    assert designs[1]["source"] == "optimized"
    episodes = RunDirectory(tmp_path / "run").read_episodes()
    # One log row per individual episode of every design: a fresh individual per design
    # (no copy) continues the run's log instead of truncating it.
    updates = (tmp_path / "run" / "logs" / "session-0" / "individual" / "progress.csv").read_text()
    trained = sum(row["collector"] == "individual" for row in episodes)
    assert len(updates.splitlines()) - 1 == trained
    betas = {row["beta"] for row in episodes}
    if method == "c2_fixed_bc":
        assert betas == {0.4}  # the "Fixed Term" ablation never moves beta


def test_closing_the_trainer_closes_its_log_files(tmp_path):
    config = tiny_config()
    env = gym.make(config.env_id, max_episode_steps=config.episode_length)
    trainer = ConcurrentTrainer(env, get_method("c2"), config, log_dir=tmp_path)
    models = (trainer.individual, trainer.population)
    files = [f.file for m in models for f in m.logger.output_formats if hasattr(f, "file")]
    assert len(files) == 2 and not any(f.closed for f in files)  # the two progress.csv
    trainer.close()
    assert all(f.closed for f in files)


def test_same_seed_same_designs_and_resume_after_kill(tmp_path):
    config = tiny_config(design_iterations=4, seed=3)
    run_codesign(config, tmp_path / "a", progress=False)
    reference = read_designs(tmp_path / "a")

    overrides = [
        f"--override={k}={json.dumps(v)}" for k, v in TINY.items() if k != "design_iterations"
    ]
    args = [
        "run",
        "--env",
        config.env_id,
        "--method",
        "c2",
        "--profile",
        "smoke",
        "--seed",
        "3",
        "--device",
        "cpu",
        "--out",
        str(tmp_path / "b"),
        "--no-progress",
        "--override=design_iterations=4",
        *overrides,
    ]
    proc = subprocess.Popen(
        [sys.executable, "-m", "c2bench.cli", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    episodes = tmp_path / "b" / "episodes.csv"
    deadline = time.time() + 240
    # Kill in the middle of the second design's training (episode rows 1..2 are design 0).
    while time.time() < deadline and proc.poll() is None:
        if episodes.exists() and len(episodes.read_text().splitlines()) >= 4:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "b" / "summary.json").exists()

    # Without --resume the directory is refused, with it the run completes.
    assert c2_main(args) == 2
    assert c2_main([*args, "--resume"]) == 0
    resumed = read_designs(tmp_path / "b")
    assert [d["morph"] for d in resumed] == [d["morph"] for d in reference]
    assert [d["eval_return"] for d in resumed] == [d["eval_return"] for d in reference]
    rows = (tmp_path / "b" / "episodes.csv").read_text().splitlines()
    assert rows == (tmp_path / "a" / "episodes.csv").read_text().splitlines()


def test_c2_and_random_share_their_initial_iterations(tmp_path):
    # The report compares methods on the later iterations only because the initial ones are
    # the same run for every method with the C2 networks: nothing method-specific (search,
    # sampler, surrogate) may draw from the training's random streams before the search.
    config = dict(design_iterations=3, n_initial_designs=2)
    for method in ("c2", "random"):
        run_codesign(tiny_config(method=method, **config), tmp_path / method, progress=False)
    c2, rnd = (read_designs(tmp_path / m) for m in ("c2", "random"))
    assert [d["eval_returns"] for d in c2[:2]] == [d["eval_returns"] for d in rnd[:2]]
    assert [d["morph"] for d in c2[:2]] == [d["morph"] for d in rnd[:2]]
    episodes = [(tmp_path / m / "episodes.csv").read_text().splitlines() for m in ("c2", "random")]
    first = 1 + 2 * TINY["initial_episodes"]  # the header and the initial iterations' rows
    assert episodes[0][:first] == episodes[1][:first]
    assert c2[2]["source"] == "optimized" and rnd[2]["source"] == "random"


def test_run_directory_of_another_run_is_not_overwritten(tmp_path):
    run_codesign(tiny_config(design_iterations=1, n_initial_designs=1), tmp_path, progress=False)
    before = (tmp_path / "config.json").read_text()
    with pytest.raises(FileExistsError, match="--resume"):
        CoDesignRun(tiny_config(design_iterations=1), tmp_path, progress=False)
    with pytest.raises(ValueError, match=r"another run's config \(differs in \['seed'\]\)"):
        CoDesignRun(tiny_config(design_iterations=1, seed=1), tmp_path, resume=True, progress=False)
    assert (tmp_path / "config.json").read_text() == before


def test_a_run_saved_before_a_config_key_existed_resumes(tmp_path):
    config = tiny_config(design_iterations=1, n_initial_designs=1)
    summary = run_codesign(config, tmp_path, progress=False)
    saved = json.loads((tmp_path / "config.json").read_text())
    del saved["actor_squash"]  # as written by a version without that key
    (tmp_path / "config.json").write_text(json.dumps(saved))
    assert run_codesign(config, tmp_path, resume=True, progress=False) == summary
    changed = tiny_config(design_iterations=1, n_initial_designs=1, actor_squash="inward")
    with pytest.raises(ValueError, match=r"differs in \['actor_squash'\]"):
        CoDesignRun(changed, tmp_path, resume=True, progress=False)


def test_bad_input_fails_before_training(tmp_path, capsys):
    base = ["run", "--env", "C2HalfCheetah-v0", "--profile", "smoke", "--out", str(tmp_path / "x")]
    assert c2_main([*base, "--method", "nope"]) == 2
    assert "method = 'nope' must be one of ['c2'" in capsys.readouterr().err
    assert c2_main(["run", "--env", "Nope-v0", "--out", str(tmp_path / "y")]) == 2
    assert "env 'Nope-v0' cannot be made" in capsys.readouterr().err
    assert c2_main([*base, "--profile", "huge"]) == 2
    assert c2_main([*base, "--override", "batch_size=-1"]) == 2
    assert "batch_size = -1" in capsys.readouterr().err
    bad = [[1.0, 1.0, 1.0, 1.0, 1.0, 3.0]]
    with pytest.raises(ValueError, match=r"initial_designs\[0\] .*'front_foot' = 3.0 is outside"):
        CoDesignRun(tiny_config(initial_designs=bad), tmp_path / "z", progress=False)
    assert not (tmp_path / "x").exists() and not (tmp_path / "z").exists()


def test_surrogate_ranks_the_better_design_first():
    """A population critic trained on data where design 1.4 earns reward 1 and 0.6 earns 0."""
    rng = np.random.default_rng(0)
    n = 4000
    morph = rng.choice([0.6, 1.4], size=(n, 1))
    states = rng.uniform(-1, 1, size=(n, 2))
    actions = rng.uniform(-1, 1, size=(n, 1))
    data = {
        "observations": np.hstack([states, morph]),
        "next_observations": np.hstack([rng.uniform(-1, 1, size=(n, 2)), morph]),
        "actions": actions,
        "rewards": (morph[:, 0] > 1.0).astype(np.float32),
        "dones": np.zeros(n),
    }
    obs_space = spaces.Box(np.array([-1, -1, 0.5]), np.array([1, 1, 1.5]), dtype=np.float64)
    model = TD3BC.from_spaces(
        obs_space,
        spaces.Box(-1, 1, (1,)),
        gamma=0.9,
        seed=0,
        policy_kwargs={"net_arch": [64, 64]},
        device="cpu",
    )
    model.learn_offline(data, gradient_steps=1500, batch_size=128)
    surrogate = QSurrogate(model, data["observations"][:64], slice(2, 3))
    scores = surrogate(np.array([[0.6], [1.4]]))
    assert scores[1] > scores[0] + 3.0  # true values 0 and 1 / (1 - 0.9) = 10
    assert surrogate.n_evaluations == 2 * 64


class MassOnRail(MorphologyMixin, gym.Env):
    """A user's own env: a cart whose 'mass' scale factor is the design (the README contract)."""

    def __init__(self, morph=None):
        self._init_morphology(["mass"], morph)
        self.observation_space = spaces.Box(
            np.array([-np.inf, -np.inf, 0.5]), np.array([np.inf, np.inf, 1.5]), dtype=np.float64
        )
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def _apply_morph(self):
        pass

    def export_design(self, path):
        Path(path).write_text(json.dumps(self.morph_dict()))
        return {"morph": self.morph_dict()}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._morph_from_reset_options(options)
        self.x, self.v = self.np_random.uniform(-0.1, 0.1, size=2)
        return self._obs(), {}

    def step(self, action):
        self.v += 0.05 * float(action[0]) / self._morph[0]  # lighter carts accelerate faster
        self.x += 0.05 * self.v
        return self._obs(), self.v, False, False, {}

    def _obs(self):
        return np.array([self.x, self.v, self._morph[0]])


def test_a_users_env_and_method_plug_into_the_loop(tmp_path):
    gym.register("MassOnRail-v0", entry_point=MassOnRail)
    spec = register_method(
        MethodSpec("c2_tpe_test", "C2 with TPE", "adaptive_bc", "td3bc", "bo", sampler="tpe")
    )
    try:
        config = tiny_config("MassOnRail-v0", method=spec.name, design_iterations=3)
        designs, summary = check_run_directory_after(tmp_path, config)
        assert (
            json.loads((tmp_path / "run" / summary["best_design_file"]).read_text())["mass"]
            == (summary["best"]["morph"]["mass"])
        )
        assert designs[-1]["source"] == "optimized"
    finally:
        del METHODS[spec.name]
        del gym.registry["MassOnRail-v0"]


def test_the_env_is_built_once_on_the_way_into_the_loop(tmp_path, monkeypatch):
    # check_config (before anything is written) hands its checked env to the loop.
    import c2algos.codesign.loop as loop

    built = []
    make_env = loop.make_env
    monkeypatch.setattr(loop, "make_env", lambda config: built.append(config) or make_env(config))
    run = CoDesignRun(
        tiny_config(design_iterations=1, n_initial_designs=1), tmp_path, progress=False
    )
    try:
        assert len(built) == 1 and run.codesign.env is run._checked.env
    finally:
        run._stack.close()


def test_a_resume_checks_its_config_and_builds_its_loop_once(tmp_path, monkeypatch):
    # The checkpoint's tensor shapes are checked against the run's own loop, before it loads
    # the checkpoint: no second env, method lookup or CoDesign (issue 44).
    from collections import Counter

    import c2algos.codesign.loop as loop

    config = tiny_config(design_iterations=2, n_initial_designs=1, episodes_per_design=1)
    CoDesignRun(config, tmp_path, progress=False).run_until(1)
    calls = Counter()
    for name in ("make_env", "get_method"):
        real = getattr(loop, name)
        monkeypatch.setattr(
            loop, name, lambda *a, _real=real, _name=name: calls.update([_name]) or _real(*a)
        )
    init = loop.CoDesign.__init__
    monkeypatch.setattr(
        loop.CoDesign,
        "__init__",
        lambda self, *a, **k: calls.update(["CoDesign"]) or init(self, *a, **k),
    )
    run = CoDesignRun(config, tmp_path, resume=True, progress=False)
    try:
        assert calls == {"make_env": 1, "get_method": 1, "CoDesign": 1}
        assert run.codesign.progress.iteration == 1 and run.codesign.env is run._checked.env
    finally:
        run._stack.close()
    # Its SB3 logs went to the run directory's new session, as a fresh start's.
    assert (tmp_path / "logs" / "session-1" / "individual" / "progress.csv").exists()


@pytest.mark.parametrize("learner", ["adaptive_bc", "td3", "sac", "bcq"])
def test_lean_actions_are_those_of_sb3s_predict_bit_for_bit(learner):
    # The rollouts, evaluations and probe act through predict_actions (no eval-mode walk per
    # step): same actions as model.predict, deterministic and sampled, one state or a batch.
    from c2algos._sb3 import predict_actions
    from c2algos.codesign.methods import LEARNERS

    config = tiny_config()
    env = gym.make(config.env_id, max_episode_steps=config.episode_length)
    model = LEARNERS[learner](env, config, "cpu")
    # A non-symmetric action box, so that unscale_action is not the identity.
    model.policy.action_space = spaces.Box(-0.3, 0.7, env.action_space.shape, np.float32)
    rng = np.random.default_rng(0)
    states = rng.normal(size=(5, env.observation_space.shape[0]))
    model.policy.set_training_mode(False)
    for obs in (states[0], states, states.astype(np.float32)):
        for deterministic in (True, False):
            th.manual_seed(1)
            expected, _ = model.predict(obs, deterministic=deterministic)
            th.manual_seed(1)
            actions = predict_actions(model.policy, obs, deterministic)
            assert actions.shape == expected.shape and actions.dtype == expected.dtype
            assert actions.tobytes() == expected.tobytes()
            assert np.all(actions >= -0.3) and np.all(actions <= 0.7)
    env.close()


class _Batches:
    """Replays fixed batches (the same for the stacked and the one-by-one updates)."""

    def __init__(self, batches):
        self.batches, self.next = batches, 0

    def sample(self, batch_size, env=None):
        batch = self.batches[self.next % len(self.batches)]
        self.next += 1
        return batch


def _stack_pair(steps):
    from stable_baselines3.common.logger import configure

    from c2algos.codesign.buffers import GrowingReplayBuffer
    from c2algos.codesign.methods import LEARNERS

    config = tiny_config(net_arch=[32, 32], target_policy_noise=0.0, policy_delay=2)
    env = gym.make(config.env_id, max_episode_steps=40)
    th.manual_seed(0)
    population = LEARNERS["td3bc"](env, config, "cpu")
    individual = LEARNERS["adaptive_bc"](env, config, "cpu")
    buffer = GrowingReplayBuffer(1000, env.observation_space, env.action_space, "cpu")
    rng = np.random.default_rng(0)
    n, obs_dim = 400, env.observation_space.shape[0]
    obs = rng.normal(size=(n, obs_dim))
    buffer.extend(obs, obs + rng.normal(0, 0.1, obs.shape), rng.uniform(-1, 1, (n, 6)),
                  rng.normal(size=n), rng.random(n) < 0.05, np.zeros(n))  # fmt: skip
    np.random.seed(0)
    batches = [[buffer.sample(32) for _ in range(steps)] for _ in range(2)]
    for model, own in zip((population, individual), batches, strict=True):
        model.replay_buffer = _Batches(own)
        model.set_logger(configure(None, []))
    env.close()
    return population, individual


def test_stacked_updates_take_the_same_steps_as_one_by_one_within_float_tolerance():
    # 100 gradient steps of the population (TD3BC) and the individual (AdaptiveBCTD3), the same
    # batches: together as batched products (stacked_train) and each model's train() alone.
    import copy

    from c2algos.stacked import stacked_train

    steps = 100
    alone = _stack_pair(steps)
    stacked = tuple(copy.deepcopy(m) for m in alone)
    for a, b in zip(alone, stacked, strict=True):
        assert all(
            th.equal(p, q)
            for p, q in zip(a.policy.parameters(), b.policy.parameters(), strict=True)
        )
    keys = ("train/critic_loss", "train/actor_loss", "train/bc_loss", "train/q_normaliser")
    losses = {"alone": [], "stacked": []}
    for _ in range(steps):
        for model in alone:
            model.train(gradient_steps=1, batch_size=32)
        stacked_train(list(stacked), gradient_steps=1, batch_size=32)
        for name, models in (("alone", alone), ("stacked", stacked)):
            losses[name].append(
                [m.logger.name_to_value.get(k, np.nan) for m in models for k in keys]
            )
    a, b = np.array(losses["alone"]), np.array(losses["stacked"])
    np.testing.assert_allclose(b, a, rtol=1e-4, atol=1e-6)
    assert np.std(a[:, 0]) > 0  # the losses moved: the steps trained something
    for x, y in zip(alone, stacked, strict=True):
        assert x.n_updates == y.n_updates == steps
        for p, q in zip(x.policy.parameters(), y.policy.parameters(), strict=True):
            th.testing.assert_close(q, p, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("method", ["c2", "coadapt_sp"])
def test_the_trainers_stacked_updates_take_every_networks_steps(method):
    # The shared steps stacked, the rest of the individual's alone; a pair that cannot be
    # stacked (SAC) keeps the one-by-one updates.
    from c2algos.codesign import CoDesign
    from c2algos.stacked import stacking_problem

    config = tiny_config(method=method, pop_updates_per_episode=12, ind_updates_per_episode=20)
    loop = CoDesign(config)
    trainer = loop.trainer
    trainer.stacked_updates = True
    try:
        trainer.start_design(np.asarray(loop.choose_design(0)["morph"]))
        trainer.train_episode(0, update=False)
        assert trainer._can_stack() == (method == "c2")
        assert (stacking_problem([trainer.population, trainer.individual]) is None) == (
            method == "c2"
        )
        before = [p.detach().clone() for p in trainer.population.policy.parameters()]
        for episode in (1, 2):
            trainer.train_episode(episode)
        assert trainer.population.n_updates == 24 and trainer.individual.n_updates == 40
        after = list(trainer.population.policy.parameters())
        assert any(not th.equal(a, b) for a, b in zip(after, before, strict=True))
        assert trainer.timing["pop_update_s"] > 0 and trainer.timing["ind_update_s"] > 0
    finally:
        loop.close()
