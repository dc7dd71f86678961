"""``c2 eval`` and ``c2 export-dataset`` on run directories from someone else: nothing in a run
directory chooses code to run (a crafted SB3 zip, ``policy_class`` or ``env_id`` runs nothing,
a marker file their code would write never appears), a normal run replays with the returns
SB3's own load gives, and a Minari dataset recovers a design it holds."""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from tiny_run import make_tiny_sweep

import c2envs  # noqa: F401  (registers the C2 env ids)
from c2algos import AdaptiveBCTD3
from c2algos.codesign import make_env
from c2algos.codesign.trainer import rollout
from c2bench.cli import main as c2_main
from c2bench.evaluate import evaluate_run
from c2bench.run_settings import RunSettings
from c2bench.rundir import RunDirectory


@pytest.fixture(scope="module")
def made_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_tiny_sweep(tmp_path_factory.mktemp("replay"))


@pytest.fixture
def run(made_run: Path, tmp_path: Path) -> RunDirectory:
    """A copy of the made run, to damage."""
    return RunDirectory(shutil.copytree(made_run, tmp_path / "run"))


class _WritesMarker:
    """Unpickling it runs code: it creates the file ``path``."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return exec, (f"open({self.path!r}, 'w').close()",)


def _rewrite_zip(path: Path, member: str, data: bytes) -> None:
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    members[member] = data
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)


def _edit_lines(path: Path, edit) -> None:
    records = [json.loads(line) for line in path.read_text().splitlines()]
    for record in records:
        edit(record)
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def _plugin(folder: Path, name: str, marker: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A module ``name`` on the import path whose import creates ``marker``."""
    (folder / f"{name}.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.delitem(sys.modules, name, raising=False)


def _sb3_returns(run: RunDirectory, iteration: int, seeds: list[int]) -> list[float]:
    """The returns of SB3's own ``load`` of the iteration's zip (which unpickles it)."""
    config = RunSettings.from_saved(run.read_config()).config
    env = make_env(config)
    record = run.read_designs()[iteration]
    env.unwrapped.set_morph(list(record["morph"].values()))
    model = AdaptiveBCTD3.load(run.policy_path(iteration), device="cpu")
    try:
        return [float(rollout(env, model, seed)["episode_return"]) for seed in seeds]
    finally:
        env.close()


def test_a_normal_run_replays_with_the_returns_of_sb3s_own_load(run: RunDirectory) -> None:
    for record in run.read_designs():
        result = evaluate_run(run.root, str(record["iteration"]))
        assert result["returns"] == record["eval_returns"]  # the recorded evaluation, exactly
        assert result["returns"] == _sb3_returns(run, record["iteration"], result["seeds"])


def test_a_crafted_zip_runs_nothing(
    run: RunDirectory, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    marker = tmp_path / "pwned"
    policy = run.policy_path(run.read_summary()["best"]["iteration"])
    data = json.loads(zipfile.ZipFile(policy).read("data"))
    payload = base64.b64encode(pickle.dumps(_WritesMarker(marker))).decode()
    data["observation_space"][":serialized:"] = payload
    _rewrite_zip(policy, "data", json.dumps(data).encode())
    with pytest.raises(Exception):  # noqa: B017, PT011 - only what it ran matters
        AdaptiveBCTD3.load(policy, device="cpu")  # the zip is live: SB3 runs its pickle
    assert marker.exists()
    marker.unlink()
    expected = run.read_summary()["best"]["eval_return"]
    assert c2_main(["eval", str(run.root)]) == 0  # the weights alone replay the design
    assert f"mean return {expected:.4f}" in capsys.readouterr().out
    assert not marker.exists()

    # A pickle in place of the weights: torch.load(weights_only=True) refuses it.
    _rewrite_zip(policy, "policy.pth", pickle.dumps(_WritesMarker(marker)))
    assert c2_main(["eval", str(run.root)]) == 2
    err = capsys.readouterr().err
    assert "policy.pth is not plain weights" in err and "nothing in it was run" in err
    assert not marker.exists()


def test_a_crafted_policy_class_imports_nothing(
    run: RunDirectory, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    marker = tmp_path / "pwned"
    _plugin(tmp_path, "c2_crafted_policy", marker, monkeypatch)
    _edit_lines(run.designs, lambda r: r.update(policy_class="c2_crafted_policy:Policy"))
    assert c2_main(["eval", str(run.root), "--design", "0"]) == 2
    err = capsys.readouterr().err
    assert "policy_class 'c2_crafted_policy:Policy' is not the learner of method 'c2'" in err
    assert "c2algos.adaptive_bc:AdaptiveBCTD3" in err
    assert not marker.exists() and "c2_crafted_policy" not in sys.modules


def test_a_crafted_env_id_imports_nothing_unless_the_user_says_so(
    run: RunDirectory, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    marker = tmp_path / "pwned"
    _plugin(tmp_path, "c2_crafted_env", marker, monkeypatch)
    config = run.read_config()
    run.write_config({**config, "env_id": "c2_crafted_env:C2HalfCheetah-v0"})
    for command in (["eval", str(run.root)], ["export-dataset", str(run.root), str(tmp_path)]):
        assert c2_main(command) == 2
        err = capsys.readouterr().err
        assert "env_id 'c2_crafted_env:C2HalfCheetah-v0' names the module 'c2_crafted_env'" in err
        assert "pass `c2 --import c2_crafted_env`" in err
        assert not marker.exists() and "c2_crafted_env" not in sys.modules
    # The user's own --import is trust: the module is imported, and the run replays.
    assert c2_main(["--import", "c2_crafted_env", "eval", str(run.root)]) == 0
    assert marker.exists()


def test_an_unregistered_method_or_env_is_a_clear_error(run: RunDirectory, capsys) -> None:
    config = run.read_config()
    run.write_config({**config, "method": "nonesuch"})
    assert c2_main(["eval", str(run.root)]) == 2
    assert "method = 'nonesuch' must be one of" in capsys.readouterr().err
    run.write_config({**config, "env_id": "Nonesuch-v0"})
    assert c2_main(["eval", str(run.root)]) == 2
    assert "env_id 'Nonesuch-v0' is not a registered env id" in capsys.readouterr().err


def test_a_design_with_other_coordinates_is_a_clear_error(run: RunDirectory, capsys) -> None:
    def rename(record: dict) -> None:
        record["morph"] = {f"other_{name}": value for name, value in record["morph"].items()}

    _edit_lines(run.designs, rename)
    assert c2_main(["eval", str(run.root), "--design", "0"]) == 2
    err = capsys.readouterr().err
    assert "designs.jsonl: iteration 0: design coordinates ['other_back_foot'," in err
    assert "the env's are ['back_thigh', 'back_shin'," in err


def test_weights_that_do_not_fit_the_config_are_a_clear_error(run: RunDirectory, capsys) -> None:
    run.write_config({**run.read_config(), "net_arch": [32, 32]})
    assert c2_main(["eval", str(run.root), "--design", "1"]) == 2
    err = capsys.readouterr().err
    assert "iteration-001.zip: its weights do not fit the AdaptiveBCTD3 of method 'c2'" in err
    assert "size mismatch" in err
    assert "net_arch [32, 32]" in err
    run.policy_path(1).unlink()
    assert c2_main(["eval", str(run.root), "--design", "1"]) == 2
    assert "iteration-001.zip: missing policy file" in capsys.readouterr().err


def test_a_minari_dataset_recovers_the_designs_it_holds(
    run: RunDirectory, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    assert c2_main(["export-dataset", str(run.root), str(tmp_path / "datasets")]) == 0
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    dataset = minari.load_dataset("c2/C2HalfCheetah-c2-seed0-v0")
    records = run.read_designs()
    designs = {r["iteration"]: list(r["morph"].values()) for r in records}
    best = list(run.read_summary()["best"]["morph"].values())
    for eval_env in (False, True):  # the env spec and the eval env spec: the best design
        env = dataset.recover_environment(eval_env=eval_env)
        assert env.unwrapped.morph.tolist() == best
        env.close()
    for episode in dataset.iterate_episodes():
        design = designs[int(episode.infos["iteration"][0])]
        assert np.array_equal(
            episode.infos["morph"], np.tile(design, (len(episode.infos["iteration"]), 1))
        )
        assert np.allclose(episode.observations[:, -len(design) :], design)
        env = dataset.recover_environment(morph=episode.infos["morph"][0])
        assert env.unwrapped.morph.tolist() == design  # an episode's own design
        obs, _ = env.reset(seed=0)
        assert np.allclose(obs[-len(design) :], design)
        env.close()


@pytest.mark.parametrize("episodes", ["0", "-3"])
def test_eval_refuses_episodes_below_one_naming_the_flag_and_its_range(
    run: RunDirectory, episodes: str, capsys
) -> None:
    """``--episodes 0`` was read as "the recorded count" (issue 49 item 16)."""
    with pytest.raises(SystemExit) as exit_info:
        c2_main(["eval", str(run.root), "--episodes", episodes])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --episodes: must be an integer >= 1, got '{episodes}'" in err
    assert "Traceback" not in err
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match=r"episodes = .* must be an integer >= 1"):
            evaluate_run(run.root, episodes=bad)
    result = evaluate_run(run.root, episodes=np.int64(1))  # NumPy's ints are ints
    assert len(result["returns"]) == 1 == len(result["seeds"])
