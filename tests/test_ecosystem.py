"""The suite in the field's ecosystem: replaying runs, plug-ins from the shell, env kwargs,
fixed design sequences, Optuna studies a dashboard can show."""

import hashlib
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import optuna
import pytest
import torch as th
from budgets import TINY as BUDGET

import c2envs  # noqa: F401
from c2bench import RunDirectory, resolve_config, resolve_run, run_codesign
from c2bench.cli import main as c2_main
from c2bench.history import HISTORY_STUDY

REPO = Path(__file__).resolve().parents[1]
TINY = {**BUDGET, "episodes_per_design": 1, "eval_episodes": 2}


def tiny(env_id="C2HalfCheetah-v0", method="c2", env_kwargs=None, **extra):
    return resolve_config(env_id, method, "smoke", 0, "cpu", {**TINY, **extra}, env_kwargs)


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "run"
    settings = resolve_run("C2HalfCheetah-v0", "c2", "smoke", 0, "cpu", TINY)  # labelled smoke
    run_codesign(settings, out, progress=False)
    return out


def test_c2_eval_reproduces_the_recorded_returns_and_writes_a_video(smoke_run, capsys, tmp_path):
    rundir = RunDirectory(smoke_run)
    best = rundir.read_summary()["best"]
    video = tmp_path / "best.mp4"
    assert c2_main(["eval", str(smoke_run), "--video", str(video)]) == 0
    out = capsys.readouterr().out
    assert f"mean return {best['eval_return']:.4f}" in out
    assert video.stat().st_size > 10_000 and video.read_bytes()[4:8] == b"ftyp"
    # Any iteration, on its own recorded seeds.
    record = rundir.read_designs()[0]
    assert c2_main(["eval", str(smoke_run), "--design", "0", "--episodes", "1"]) == 0
    assert f"return {record['eval_returns'][0]:.4f}" in capsys.readouterr().out
    assert c2_main(["eval", str(smoke_run), "--design", "9"]) == 2
    assert "outside the finished iterations [0, 2]" in capsys.readouterr().err


def test_c2_eval_video_is_one_file_with_a_progress_bar_and_small_frames(
    smoke_run, capsys, tmp_path
):
    imageio = pytest.importorskip("imageio.v2")
    folder = tmp_path / "videos"
    video = folder / "best_hc.mp4"
    assert c2_main(["eval", str(smoke_run), "--video", str(video)]) == 0
    captured = capsys.readouterr()
    assert sorted(p.name for p in folder.iterdir()) == ["best_hc.mp4"]  # no -episode-1 file
    assert captured.out.count("video: ") == 1 and f"video: {video}" in captured.out
    assert "video best_hc.mp4" in captured.err and "step" in captured.err  # the progress bar
    episodes, steps = TINY["eval_episodes"], TINY["episode_length"]
    frames = imageio.mimread(video, memtest=False)
    # Both episodes in the one file, every 2nd step and each reset, at 320 x 240.
    assert len(frames) == episodes * (1 + steps // 2)
    assert frames[0].shape == (240, 320, 3)
    reader = imageio.get_reader(video)
    assert reader.get_meta_data()["fps"] == pytest.approx(20 / 2)  # the robot's time
    reader.close()
    # Every step at another size; bad sizes are refused in one line, nothing written.
    assert c2_main(["eval", str(smoke_run), "--video", str(video), "--video-every", "1",
                    "--video-size", "160x120", "--episodes", "1", "--no-progress"]) == 0  # fmt: skip
    assert "video" not in capsys.readouterr().err
    frames = imageio.mimread(video, memtest=False)
    assert len(frames) == 1 + steps and frames[0].shape == (120, 160, 3)
    assert c2_main(["eval", str(smoke_run), "--video", str(tmp_path / "x.mp4"),
                    "--video-size", "big"]) == 2  # fmt: skip
    assert "--video-size 'big' must be WIDTHxHEIGHT" in capsys.readouterr().err
    assert not (tmp_path / "x.mp4").exists()
    assert sorted(p.name for p in folder.iterdir()) == ["best_hc.mp4"]


def test_the_history_study_holds_every_design_iteration(smoke_run):
    storage = RunDirectory(smoke_run).study_storage()
    study = optuna.load_study(study_name=HISTORY_STUDY, storage=storage)
    records = RunDirectory(smoke_run).read_designs()
    assert [t.value for t in study.trials] == [r["eval_return"] for r in records]
    assert [t.params for t in study.trials] == [r["morph"] for r in records]
    assert study.metric_names == ["eval_return"]
    assert study.user_attrs == {
        "env_id": "C2HalfCheetah-v0",
        "method": "c2",
        "seed": 0,
        "profile": "smoke",
    }
    assert [t.user_attrs["source"] for t in study.trials] == ["initial", "optimized", "optimized"]
    search = optuna.load_study(study_name="iteration-002", storage=storage)
    assert search.metric_names == ["surrogate_q"]
    assert search.user_attrs["iteration"] == 2 and search.user_attrs["method"] == "c2"
    assert search.user_attrs["env_id"] == "C2HalfCheetah-v0" and search.user_attrs["seed"] == 0


def dashboard_get(app, path):
    from wsgiref.util import setup_testing_defaults

    environ = {"PATH_INFO": path, "REQUEST_METHOD": "GET"}
    setup_testing_defaults(environ)
    status = []
    body = b"".join(app(environ, lambda s, h, exc_info=None: status.append(s)))
    assert status[0].startswith("200"), status
    return json.loads(body)


def test_optuna_dashboard_lists_the_history(smoke_run):
    """Through optuna-dashboard's own web API (its WSGI app, as `optuna-dashboard` serves it)."""
    dashboard = pytest.importorskip("optuna_dashboard")
    app = dashboard.wsgi(RunDirectory(smoke_run).study_storage())
    studies = {s["study_name"]: s for s in dashboard_get(app, "/api/studies")["study_summaries"]}
    assert HISTORY_STUDY in studies and "iteration-002" in studies
    detail = dashboard_get(app, f"/api/studies/{studies[HISTORY_STUDY]['study_id']}")
    records = RunDirectory(smoke_run).read_designs()
    assert [t["values"][0] for t in detail["trials"]] == [r["eval_return"] for r in records]


def test_env_kwargs_reach_every_env_of_the_loop(tmp_path, capsys):
    out = tmp_path / "ant"
    args = ["run", "--env", "c2envs:C2Ant-v0", "--profile", "smoke", "--out", str(out)]
    args += [f"--override={k}={v}" for k, v in {**TINY, "design_iterations": 2}.items()]
    args += ["--env-kwargs", "include_cfrc_ext_in_observation=false", "--no-progress"]
    assert c2_main(args) == 0
    rundir = RunDirectory(out)
    assert rundir.read_config()["env_kwargs"] == {"include_cfrc_ext_in_observation": False}
    manifest = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in rundir.chunks.glob("*")}
    chunk = next(rundir.load_chunks(manifest))[1]
    assert chunk["observations"].shape[1] == 27 + 8  # v5 without contact forces, + the design
    capsys.readouterr()
    assert c2_main([*args[:-3], "--env-kwargs", "no_such_arg=1", "--out", str(tmp_path / "x")]) == 2
    assert "env_kwargs" in capsys.readouterr().err


def test_a_fixed_design_sequence_and_the_population_evaluation(tmp_path):
    sequence = [[0.8] * 6, [1.2] * 6]
    config = tiny(design_sequence=sequence, eval_population=True)
    run_codesign(config, tmp_path / "run", progress=False)
    designs = RunDirectory(tmp_path / "run").read_designs()
    assert [d["source"] for d in designs] == ["initial", "sequence", "sequence"]
    assert [list(d["morph"].values()) for d in designs[1:]] == sequence
    assert all(np.isfinite(d["eval_return_population"]) for d in designs)
    with pytest.raises(ValueError, match="design_sequence has 1 designs"):
        run_codesign(tiny(design_sequence=sequence[:1]), tmp_path / "short", progress=False)


def test_alternate_random_designs(tmp_path):
    run_codesign(tiny(design_iterations=4, alternate_random_designs=True), tmp_path, progress=False)
    sources = [d["source"] for d in RunDirectory(tmp_path).read_designs()]
    assert sources == ["initial", "optimized", "random", "optimized"]


def test_a_method_module_plugs_in_from_the_shell(tmp_path):
    plugin = tmp_path / "my_methods.py"
    plugin.write_text(
        textwrap.dedent(
            """
            from c2algos.codesign import MethodSpec, register_method

            register_method(
                MethodSpec("c2_tpe", "C2 with TPE", "adaptive_bc", "td3bc", "bo", sampler="tpe")
            )
            """
        )
    )
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "c2bench.cli", "--import", "my_methods", "run"]
    cmd += ["--env", "C2HalfCheetah-v0", "--method", "c2_tpe", "--out", str(out), "--no-progress"]
    cmd += [f"--override={k}={v}" for k, v in {**TINY, "design_iterations": 2}.items()]
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    assert RunDirectory(out).read_config()["method"] == "c2_tpe"


def test_version():
    done = subprocess.run(
        [sys.executable, "-m", "c2bench.cli", "--version"], capture_output=True, text=True
    )
    assert done.returncode == 0 and done.stdout.startswith("c2 ")


def test_a_minari_dataset_of_a_run_loads_and_trains_td3bc(smoke_run, tmp_path, monkeypatch, capsys):
    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    from c2algos import TD3BC

    assert c2_main(["export-dataset", str(smoke_run), str(tmp_path)]) == 0
    assert "c2/C2HalfCheetah-c2-seed0-v0: 4 episodes, 160 steps" in capsys.readouterr().out
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    dataset = minari.load_dataset("c2/C2HalfCheetah-c2-seed0-v0")
    episodes = list(dataset.iterate_episodes())
    records = RunDirectory(smoke_run).read_designs()
    assert sorted({int(e.infos["iteration"][0]) for e in episodes}) == [
        r["iteration"] for r in records
    ]
    for episode in episodes:  # the design ends every observation
        design = records[int(episode.infos["iteration"][0])]["morph"]
        assert np.allclose(episode.observations[:, -6:], list(design.values()))
    env = dataset.recover_environment()
    model = TD3BC.from_spaces(env.observation_space, env.action_space, batch_size=32, seed=0)
    before = [p.detach().clone() for p in model.actor.parameters()]
    model.learn_offline(dataset, gradient_steps=20)
    assert model.n_updates == 20
    assert any(not th.equal(a, b) for a, b in zip(before, model.actor.parameters(), strict=True))


def test_export_dataset_to_a_relative_folder(smoke_run, tmp_path, monkeypatch, capsys):
    """The documented ``c2 export-dataset RUN datasets/``: a path relative to the working folder."""
    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    monkeypatch.chdir(tmp_path)
    assert c2_main(["export-dataset", str(smoke_run), "datasets/"]) == 0, capsys.readouterr().err
    assert "MINARI_DATASETS_PATH=datasets" in capsys.readouterr().out
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    dataset = minari.load_dataset("c2/C2HalfCheetah-c2-seed0-v0")
    assert dataset.total_episodes == 4
    assert not (
        tmp_path / "datasets" / "c2" / "C2HalfCheetah-c2-seed0-v0" / "data" / "datasets"
    ).exists()


# ---------------------------------------------------------------------------- rendering
HEADLESS = {"PATH": "/usr/bin"}


@pytest.mark.parametrize(
    ("environ", "platform", "libraries", "expected"),
    [
        (HEADLESS, "linux", {"EGL", "OSMesa"}, "egl"),
        (HEADLESS, "linux", {"OSMesa"}, "osmesa"),
        (HEADLESS, "linux", set(), None),  # nothing to choose: Gymnasium's own search
        ({**HEADLESS, "MUJOCO_GL": "glfw"}, "linux", {"EGL"}, None),  # the user's choice
        ({**HEADLESS, "MUJOCO_GL": "osmesa"}, "linux", {"EGL", "OSMesa"}, None),
        ({**HEADLESS, "DISPLAY": ":0"}, "linux", {"EGL"}, None),  # GLFW opens a window
        ({**HEADLESS, "WAYLAND_DISPLAY": "wayland-0"}, "linux", {"EGL"}, None),
        ({**HEADLESS, "PYOPENGL_PLATFORM": "osmesa"}, "linux", {"EGL", "OSMesa"}, "osmesa"),
        ({**HEADLESS, "PYOPENGL_PLATFORM": "egl"}, "linux", {"OSMesa"}, None),
        (HEADLESS, "darwin", {"EGL"}, None),  # macOS renders without a DISPLAY
    ],
)
def test_the_headless_gl_backend_choice(environ, platform, libraries, expected):
    from c2envs.rendering import choose_gl_backend

    assert choose_gl_backend(environ, platform, libraries.__contains__) == expected


def test_rendering_works_headless_without_mujoco_gl(tmp_path):
    # The README's snippet in a process without MUJOCO_GL and without a display; EGL is
    # installed here (CI installs libegl for it).
    code = textwrap.dedent(
        """
        import os, gymnasium as gym, numpy as np, c2envs
        from gymnasium.utils.env_checker import check_env
        env = gym.make("C2HalfCheetah-v0", render_mode="rgb_array", morph=[1.0, 0.5] * 3)
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (480, 480, 3) and frame.std() > 0, frame.shape
        print(os.environ["MUJOCO_GL"])
        check_env(env.unwrapped)  # the render check included: every mode this process has
        try:
            gym.make("C2Hopper-v0", render_mode="human")
        except ValueError as exc:
            assert "needs a display" in str(exc)
        else:
            raise AssertionError("human mode without a display was not refused")
        """
    )
    environ = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    environ.pop("WAYLAND_DISPLAY", None)
    done = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code],
        env=environ, cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["egl"]


# ---------------------------------------------------------------------------- plug-in sweeps
SWEEP_TINY = """
[overrides]
episode_length = 30
design_iterations = 2
n_initial_designs = 1
initial_episodes = 1
episodes_per_design = 1
net_arch = [16, 16]
batch_size = 16
ind_updates_per_episode = 5
pop_updates_per_episode = 5
search_random_steps = 3
search_bo_steps = 1
surrogate_states = 4
eval_episodes = 1
"""


def _docs_block(page: str, language: str, first_line: str) -> str:
    """The fenced ``language`` block of a docs page whose text starts with ``first_line``."""
    text = (REPO / "docs" / page).read_text()
    blocks = re.findall(rf"```{language}\n(.*?)```", text, re.DOTALL)
    (block,) = [b for b in blocks if b.startswith(first_line)]
    return block


def _c2_in(folder, *args):
    """``python -m c2bench.cli ARGS`` in ``folder`` (the repository on the path, not ``folder``:
    a plug-in module there must be found as ``--import`` finds it)."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-m", "c2bench.cli", *args]
    return subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=600, env=env)


def test_the_documented_plugin_sweep_reaches_its_runs(tmp_path):
    """docs/guides/leaderboard.md's my_methods.py and mine.toml, as written (a tiny budget added,
    one run of the plug-in's method selected): the child run knows the method."""
    (tmp_path / "my_methods.py").write_text(
        _docs_block("guides/leaderboard.md", "python", "# my_methods.py")
    )
    toml = _docs_block("guides/leaderboard.md", "toml", 'name = "c2_tpe against c2"')
    (tmp_path / "mine.toml").write_text(toml + SWEEP_TINY)
    args = ["--import", "my_methods", "bench", "run", "mine.toml", "--out", "runs/mine"]
    done = _c2_in(tmp_path, *args, "--method", "c2_tpe", "--seed", "0")
    run_dir = tmp_path / "runs/mine/runs/C2Ant-v0/c2_tpe/seed0"
    log = (run_dir / "bench.log").read_text() if (run_dir / "bench.log").exists() else ""
    assert done.returncode == 0, done.stdout + done.stderr + log
    assert "--import=my_methods" in log and "1 of 1 runs ok" in done.stdout
    assert RunDirectory(run_dir).read_config()["method"] == "c2_tpe"
    assert RunDirectory(run_dir).is_complete()


def test_a_plugin_env_and_method_reach_a_sweeps_runs(tmp_path):
    (tmp_path / "my_envs.py").write_text(
        textwrap.dedent(
            """
            import gymnasium as gym

            gym.register("MyCheetah-v0", entry_point="c2envs.half_cheetah:C2HalfCheetahEnv")
            """
        )
    )
    (tmp_path / "my_tpe.py").write_text(
        textwrap.dedent(
            """
            from c2algos.codesign import MethodSpec, register_method

            register_method(
                MethodSpec("my_tpe", "C2 with TPE", "adaptive_bc", "td3bc", "bo", sampler="tpe")
            )
            """
        )
    )
    experiment = 'name = "plug-ins"\nprofile = "smoke"\nenvs = ["MyCheetah-v0"]\n'
    (tmp_path / "p.toml").write_text(experiment + 'methods = ["my_tpe"]\nseeds = 1\n' + SWEEP_TINY)
    imports = ["--import", "my_envs", "--import=my_tpe"]
    done = _c2_in(tmp_path, *imports, "bench", "run", "p.toml", "--out", "sweep")
    run_dir = tmp_path / "sweep/runs/MyCheetah-v0/my_tpe/seed0"
    assert done.returncode == 0, done.stdout + done.stderr + (run_dir / "bench.log").read_text()
    config = RunDirectory(run_dir).read_config()
    assert (config["env_id"], config["method"]) == ("MyCheetah-v0", "my_tpe")
    # Without the plug-ins the same sweep stops at its own check, before any run starts.
    done = _c2_in(tmp_path, "bench", "run", "p.toml", "--out", "sweep2")
    assert done.returncode == 2 and not (tmp_path / "sweep2").exists()
