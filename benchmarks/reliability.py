"""The reliability table: every way a hostile or careless user was seen to break a run, tried
through the public API and the ``c2`` command line, with "tried / held" per row.

Usage: ``python benchmarks/reliability.py [--work DIR] [--kills N] [--trials N] [--only ROW]``

Rows (each case holds when the outcome below is seen):

* bad designs: 7 envs x 12 bad designs x 4 entry points (``gym.make(morph=)``,
  ``reset(options=)``, ``set_morph``, ``c2 run --override initial_designs=``): a one-line
  ``ValueError`` (exit 2 for the CLI, no run directory left), and the env still resets.
* extreme actions: 7 envs x 5 actions (+-1e30, NaN, +-inf): no exception, a finite
  observation and a reward of sane size, or the episode ends with ``info["physics_error"]``.
* kill -9 and resume: ``c2 run`` killed at a random point, then ``--resume``: the designs and
  training rows of the uninterrupted run.
* concurrent starts: three ``c2 run`` on one folder at once (per trial): one runs, the others exit 3 (or
  2), and the result is the uninterrupted run's.
* corruption and identity: a finished run damaged one way each, then ``--resume``: refused with
  one line and the folder byte-identical, or recovered to the uninterrupted run's results.
* crafted files: a pickle in a policy zip, a ``policy_class`` and an ``env_id`` naming a module,
  symbolic links out of the run: nothing runs (a marker file never appears), nothing outside
  changes.
* leaderboard: inconsistent run directories beside a good one: each is listed under "Problems"
  with its path and ``--strict`` fails (single-field edits of a table value or a replaced
  policy among them: ``tampered``, by the hashes the run's summary records).
* hostile ``--out`` (issue 49): a folder of the user's (with names a run also writes and temp
  files of its own), ``--out ""``, an ``--out`` inside or around another run, a folder a start
  killed before its config was written: refused with one line and nothing of the user's
  changed, or started as written; a report of nested runs reads them all; ``c2 eval`` of a
  replaced policy warns.
* signals (issue 49): SIGINT then SIGINT at once (stops at once, resumes to the uninterrupted
  run), SIGINT or SIGTERM while ``c2 run`` starts (after its lock, before the run's handler)
  and while it writes the summary: no traceback, no ``.lock`` left, and the command it prints
  completes the run.

The runs are tiny (2 design iterations of 30-step episodes): the whole table takes a few
minutes on 2 cores. Exit status 1 when a row does not hold.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import hashlib
import io
import json
import math
import os
import pickle
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

import c2envs  # noqa: F401  (registers the C2 ids)
from c2bench import RunDirectory
from c2bench.cli import main as c2_main
from c2bench.rundir import tree_snapshot

ENVS = (
    "C2HalfCheetah-v0",
    "C2Ant-v0",
    "C2Hopper-v0",
    "C2Walker2d-v0",
    "C2Swimmer-v0",
    "C2Humanoid-v0",
    "C2Quadruped-v0",
)
TINY = {
    "episode_length": 30,
    "design_iterations": 2,
    "n_initial_designs": 1,
    "initial_episodes": 2,
    "episodes_per_design": 2,
    "ind_updates_per_episode": 10,
    "pop_updates_per_episode": 10,
    "batch_size": 16,
    "net_arch": [16, 16],
    "search_random_steps": 3,
    "search_bo_steps": 1,
    "surrogate_states": 4,
    "eval_episodes": 1,
}
HC = "C2HalfCheetah-v0"


# ----------------------------------------------------------------------------- helpers
class Row:
    """One line of the table: cases tried, cases held, the first few that did not."""

    def __init__(self, name: str) -> None:
        self.name, self.tried, self.held, self.failures = name, 0, 0, []

    def case(self, label: str, ok: bool, detail: str = "") -> None:
        self.tried += 1
        self.held += ok
        if not ok:
            self.failures.append(f"{label}: {detail}"[:300])

    def attempt(self, label: str, check: Callable[[], tuple[bool, str]]) -> None:
        """Run one case; an exception of the harness itself counts as not held."""
        try:
            ok, detail = check()
        except Exception as err:  # noqa: BLE001 - reported, and the row goes on
            ok, detail = False, f"{type(err).__name__}: {err}"
        self.case(label, ok, detail)


def run_args(out: Path, seed: int = 1, env: str = HC, **overrides: Any) -> list[str]:
    values = {**TINY, **overrides}
    argv = ["run", "--env", env, "--method", "c2", "--profile", "smoke", "--seed", str(seed)]
    argv += ["--device", "cpu", "--out", str(out), "--no-progress"]
    return argv + [f"--override={k}={json.dumps(v)}" for k, v in values.items()]


def c2(argv: list[str]) -> tuple[int, str]:
    """``c2 ARGV`` in this process: its exit status and stderr (stdout is dropped)."""
    err = io.StringIO()
    with (
        contextlib.redirect_stderr(err),
        contextlib.redirect_stdout(io.StringIO()),
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("always")
        try:
            code = c2_main(argv)
        except SystemExit as exit_:  # argparse
            code = exit_.code if isinstance(exit_.code, int) else 2
    return code, err.getvalue()


def c2_process(argv: list[str], **kwargs: Any) -> subprocess.Popen:
    """``c2 ARGV`` as its own process (what a user's shell starts)."""
    return subprocess.Popen(
        [sys.executable, "-m", "c2bench.cli", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def one_clean_line(err: str) -> bool:
    lines = [line for line in err.strip().splitlines() if line.strip()]
    return len(lines) == 1 and "Traceback" not in err


def results(out: Path) -> tuple[list, list] | None:
    """The designs and eval returns per iteration and the training rows, or ``None``."""
    rundir = RunDirectory(out)
    try:
        designs = [(d["morph"], d["eval_return"]) for d in rundir.read_designs()]
        return designs, rundir.read_episodes()
    except (ValueError, OSError):
        return None


def sha256_file(path: Path, digest: Path) -> None:
    """Write ``digest`` as the SHA-256 file of ``path`` (a crafted checkpoint that verifies)."""
    digest.write_text(hashlib.sha256(path.read_bytes()).hexdigest() + "\n")


class Payload:
    """Pickled, it runs ``touch MARKER`` when unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (os.system, (f"touch {self.marker}",))


class Bench:
    """The work folder, the finished reference runs and the rows."""

    def __init__(self, work: Path, kills: int, trials: int) -> None:
        self.work, self.kills, self.trials = work, kills, trials
        self.marker = work / "MARKER"
        self.runs = work / "reference"

    def fresh(self, name: str = "case") -> Path:
        return Path(tempfile.mkdtemp(prefix=f"{name}-", dir=self.work))

    def reference(self, name: str) -> Path:
        """A finished run: ``hc1``, ``hc2`` (C2HalfCheetah-v0 seeds 1, 2) or ``ant1``."""
        out = self.runs / name
        if not out.exists():
            env, seed = {"hc1": (HC, 1), "hc2": (HC, 2), "ant1": ("C2Ant-v0", 1)}[name]
            code, err = c2(run_args(out, seed, env))
            if code != 0:
                raise RuntimeError(f"the reference run {name} failed: {err}")
        return out

    def copy(self, name: str, unfinish: bool = True) -> Path:
        out = self.fresh(name) / "run"
        shutil.copytree(self.reference(name), out, symlinks=True)
        if unfinish:
            RunDirectory(out).summary.unlink()
        return out


# ----------------------------------------------------------------------------- bad designs
def bad_designs(space: gym.spaces.Box, names: tuple[str, ...]) -> dict[str, Any]:
    low, high, n = space.low.astype(float), space.high.astype(float), len(names)
    return {
        "below low": list(low - 0.1 * (high - low) - 1e-3),
        "above high": list(high + 0.1 * (high - low) + 1e-3),
        "NaN": [math.nan] * n,
        "inf": [math.inf] * n,
        "-inf": [-math.inf] * n,
        "too short": list(low[:-1]),
        "too long": [*low, low[0]],
        "unknown name": {"no_such_part": float(low[0])},
        "a string": "long legs",
        "nested": [list(low)],
        "bools": [True] * n,
        "NaN in a dict": {names[0]: math.nan},
    }


ENTRY_POINTS = ("gym.make", "reset", "set_morph")  # and c2 run, below


def _apply(entry: str, env_id: str, env: gym.Env, design: Any) -> None:
    if entry == "gym.make":
        gym.make(env_id, morph=design).reset(seed=0)
    elif entry == "reset":
        env.reset(options={"morph": design})
    else:
        env.unwrapped.set_morph(design)


def row_bad_designs(bench: Bench) -> Row:
    row = Row("bad designs (7 envs x 12 designs x 4 entry points)")
    for env_id in ENVS:
        env = gym.make(env_id)
        env.reset(seed=0)
        u = env.unwrapped
        for label, design in bad_designs(u.morph_space, tuple(u.morph_names)).items():
            for entry in ENTRY_POINTS:
                try:
                    _apply(entry, env_id, env, design)
                    ok, detail = False, "accepted"
                except ValueError as err:
                    ok, detail = len(str(err).splitlines()) == 1, str(err)
                except Exception as err:  # noqa: BLE001 - any other exception fails the case
                    ok, detail = False, f"{type(err).__name__}: {err}"
                try:
                    env.reset(seed=1)  # still usable
                except Exception as err:  # noqa: BLE001
                    ok, detail = False, f"unusable after the refusal: {err}"
                row.case(f"{env_id} {entry} {label}", ok, detail)
            out = bench.fresh("bad-design") / "run"
            toml = _toml(design)
            code, err = c2([*run_args(out, env=env_id), f"--override=initial_designs=[{toml}]"])
            ok = code == 2 and one_clean_line(err) and not out.exists()
            row.case(f"{env_id} c2 run {label}", ok, f"exit {code}: {err.strip()}")
        env.close()
    return row


def _toml(value: Any) -> str:
    """A design as a TOML value (``nan``/``inf`` are TOML floats; dicts inline tables)."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return json.dumps(value)


# ----------------------------------------------------------------------------- actions
def row_extreme_actions(bench: Bench) -> Row:
    row = Row("extreme actions (7 envs x 5 actions, 5 steps each)")
    for env_id in ENVS:
        env = gym.make(env_id)
        n = env.action_space.shape[0]
        for label, value in {
            "+1e30": 1e30,
            "-1e30": -1e30,
            "NaN": math.nan,
            "+inf": math.inf,
            "-inf": -math.inf,
        }.items():
            env.reset(seed=0)
            ok, detail = True, ""
            try:
                for _ in range(5):
                    obs, reward, terminated, truncated, info = env.step(np.full(n, value))
                    ended = terminated or truncated
                    if ended and "physics_error" in info:
                        break
                    if not (np.all(np.isfinite(obs)) and math.isfinite(reward)):
                        ok, detail = False, f"non-finite obs or reward {reward}"
                    elif abs(reward) > 1e6:
                        ok, detail = False, f"reward {reward:.3g} goes on without physics_error"
                    if not ok or ended:
                        break
            except Exception as err:  # noqa: BLE001
                ok, detail = False, f"{type(err).__name__}: {err}"
            row.case(f"{env_id} {label}", ok, detail)
        env.close()
    return row


# ----------------------------------------------------------------------------- kill -9
def row_kill_and_resume(bench: Bench) -> Row:
    row = Row(f"kill -9 at a random point and resume ({bench.kills} kills)")
    reference = results(bench.reference("hc1"))
    rng = random.Random(0)
    for k in range(bench.kills):
        out = bench.fresh("kill") / "run"
        proc = c2_process(run_args(out))
        deadline = time.time() + 120
        while time.time() < deadline and not RunDirectory(out).episodes.exists():
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 4.0))
        finished_first = proc.poll() is not None
        proc.send_signal(signal.SIGKILL)
        proc.communicate()
        code, err = c2([*run_args(out), "--resume"])
        ok = code == 0 and results(out) == reference
        note = " (it had finished before the kill)" if finished_first else ""
        row.case(f"kill {k}{note}", ok, f"exit {code}: {err.strip()[-200:]}")
    return row


# ----------------------------------------------------------------------------- concurrency
def row_concurrent_starts(bench: Bench) -> Row:
    row = Row(f"concurrent starts (3 c2 run on one folder at once, {bench.trials} trials)")
    reference = results(bench.reference("hc1"))
    for trial in range(bench.trials):
        out = bench.fresh("concurrent") / "run"
        procs = [c2_process(run_args(out)) for _ in range(3)]
        codes = []
        errs = []
        for proc in procs:
            _, err = proc.communicate(timeout=600)
            codes.append(proc.returncode)
            errs.append(err)
        others = sorted(c for c in codes if c != 0)
        ok = codes.count(0) == 1 and all(c in (2, 3) for c in others)
        ok = ok and all(one_clean_line(e) for c, e in zip(codes, errs, strict=True) if c != 0)
        ok = ok and results(out) == reference
        row.case(f"trial {trial}", ok, f"exit codes {codes}; {[e.strip()[-120:] for e in errs]}")
    return row


# ----------------------------------------------------------------------------- corruption
def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


def _foreign(bench: Bench, name: str, files: tuple[str, ...]) -> Callable[[Path], None]:
    def damage(out: Path) -> None:
        theirs = RunDirectory(bench.reference(name))
        ours = RunDirectory(out)
        for attr in files:
            for suffix in ("", ".sha256"):
                src = Path(f"{getattr(theirs, attr)}{suffix}")
                shutil.copy(src, Path(f"{getattr(ours, attr)}{suffix}"))

    return damage


def _crafted_checkpoint(bench: Bench) -> Callable[[Path], None]:
    def damage(out: Path) -> None:
        rundir = RunDirectory(out)
        buffer = io.BytesIO()
        th.save({"state": Payload(bench.marker), "coverage": {}}, buffer)
        for path in (rundir.checkpoint, rundir.previous_checkpoint):
            path.write_bytes(buffer.getvalue())
            sha256_file(path, Path(f"{path}.sha256"))

    return damage


def _cut_rotation(out: Path) -> None:
    rundir = RunDirectory(out)
    os.replace(rundir.checkpoint, rundir.previous_checkpoint)  # the first of the two renames


def _edit_config(out: Path) -> None:
    rundir = RunDirectory(out)
    config = rundir.read_config()
    rundir.config.write_text(json.dumps({**config, "seed": 7}))


def _truncate(attr: str, keep: int) -> Callable[[Path], None]:
    def damage(out: Path) -> None:
        path = getattr(RunDirectory(out), attr)
        path.write_text("".join(path.read_text().splitlines(keepends=True)[:keep]))

    return damage


def _torn_design_line(out: Path) -> None:
    path = RunDirectory(out).designs
    lines = path.read_text().splitlines(keepends=True)
    path.write_text(lines[0][:40] + "\n" + "".join(lines[1:]))


def _chunk(action: str) -> Callable[[Path], None]:
    def damage(out: Path) -> None:
        chunk = sorted(RunDirectory(out).chunks.glob("*.npz"))[1]
        chunk.unlink() if action == "delete" else _flip(chunk)

    return damage


def _stray_temps(out: Path) -> None:
    rundir = RunDirectory(out)
    # What a kill between a temp write and its rename leaves (atomic_write_bytes' names).
    checkpoint, summary = rundir.checkpoint, rundir.summary
    (checkpoint.parent / f".{checkpoint.name}.k2j4x9ab.tmp").write_bytes(b"half a checkpoint")
    (rundir.root / f".{summary.name}.q0w9e8r7.tmp").write_bytes(b"half a summary")
    (rundir.policies / ".iteration-001.zip.tmp").write_bytes(b"half a policy")


def _no_checkpoints(out: Path) -> None:
    shutil.rmtree(RunDirectory(out).checkpoint.parent)


def _remove(attr: str) -> Callable[[Path], None]:
    def damage(out: Path) -> None:
        path = getattr(RunDirectory(out), attr)
        shutil.rmtree(path) if path.is_dir() else path.unlink()

    return damage


def _new_creation(out: Path) -> None:
    rundir = RunDirectory(out)
    rundir.create(rundir.read_config())  # what `c2 run` of the same command elsewhere writes


def _edit_episode_return(out: Path) -> None:
    path = RunDirectory(out).episodes
    lines = path.read_text().splitlines()
    fields = lines[2].split(",")
    fields[2] = repr(float(fields[2]) + 1.0)  # the "return" column
    lines[2] = ",".join(fields)
    path.write_text("".join(line + "\n" for line in lines))


def _nudge_morph(record: dict) -> None:
    name, value = next(iter(record["morph"].items()))
    record["morph"][name] = 1.0 if value != 1.0 else 1.01  # inside every env's bounds


def _nudge_surrogate(record: dict) -> None:
    record["surrogate"] = (record["surrogate"] or 0.0) + 1.0


def _edit_design(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def damage(out: Path) -> None:
        path = RunDirectory(out).designs
        records = [json.loads(line) for line in path.read_text().splitlines()]
        edit(records[-1])
        path.write_text("".join(json.dumps(r) + "\n" for r in records))

    return damage


def _replace_policy(out: Path) -> None:
    policies = sorted(RunDirectory(out).policies.glob("iteration-*.zip"))
    policies[-1].write_bytes(policies[0].read_bytes())


def _torn_journal(out: Path) -> None:
    with RunDirectory(out).study.open("ab") as f:
        f.write(b'{"op_code": 5, "worker_id": "a-b", "study_id": 1, "va')


def row_corruption(bench: Bench) -> Row:
    row = Row("corruption and identity (a finished run damaged, then --resume)")
    reference = results(bench.reference("hc1"))
    refused, recovers = "refused", "recovers"
    cases: dict[str, tuple[Callable[[Path], None], str]] = {
        "another seed's checkpoints copied in": (
            _foreign(bench, "hc2", ("checkpoint", "previous_checkpoint")),
            refused,
        ),
        "another seed's newest checkpoint only": (
            _foreign(bench, "hc2", ("checkpoint",)),
            refused,
        ),
        "a C2Ant-v0 checkpoint in a C2HalfCheetah-v0 run": (
            _foreign(bench, "ant1", ("checkpoint", "previous_checkpoint")),
            refused,
        ),
        "the same command's run from another folder": (_new_creation, refused),
        "identity file deleted": (_remove("identity_file"), refused),
        "config edited (another seed)": (_edit_config, refused),
        "newest checkpoint flipped byte": (
            lambda out: _flip(RunDirectory(out).checkpoint),
            recovers,
        ),
        "both checkpoints garbage": (
            lambda out: [
                p.write_bytes(b"garbage")
                for p in (RunDirectory(out).checkpoint, RunDirectory(out).previous_checkpoint)
            ],
            refused,
        ),
        "a crafted pickle that verifies": (_crafted_checkpoint(bench), refused),
        "an episode chunk deleted": (_chunk("delete"), refused),
        "an episode chunk altered": (_chunk("flip"), refused),
        "design table shorter than the checkpoint": (_truncate("designs", 1), refused),
        "a torn design line": (_torn_design_line, refused),
        "training rows cut short": (_truncate("episodes", 3), refused),
        "policies deleted": (_remove("policies"), refused),
        "best policy deleted": (_remove("best_policy"), recovers),
        "stray temp files": (_stray_temps, recovers),
        "a rotation cut between its renames": (_cut_rotation, recovers),
        "checkpoints deleted (starts over)": (_no_checkpoints, recovers),
        "a return in the episode table edited": (_edit_episode_return, refused),
        "an in-bounds design value edited": (_edit_design(_nudge_morph), refused),
        "a surrogate value edited": (_edit_design(_nudge_surrogate), refused),
        "a policy replaced by another": (_replace_policy, refused),
        "a torn last line in optuna.journal": (_torn_journal, recovers),
    }
    for label, (damage, expected) in cases.items():
        row.attempt(label, lambda d=damage, e=expected: _damaged_resume(bench, d, e, reference))
    return row


def _damaged_resume(
    bench: Bench, damage: Callable[[Path], None], expected: str, reference: Any
) -> tuple[bool, str]:
    out = bench.copy("hc1")
    damage(out)
    before = tree_snapshot(out)
    code, err = c2([*run_args(out), "--resume"])
    if expected == "refused":
        ok = code == 2 and one_clean_line(err) and tree_snapshot(out) == before
    else:
        ok = code == 0 and results(out) == reference and not list(out.rglob(".*.tmp"))
        ok = ok and RunDirectory(out).best_policy.exists()
    ok = ok and not bench.marker.exists()
    return ok, f"expected {expected}; exit {code}: {err.strip()[-200:]}"


# ----------------------------------------------------------------------------- crafted
EVIL = "c2_reliability_evil"


def _evil_module(bench: Bench) -> None:
    """A module that leaves the marker when imported, importable from here."""
    folder = bench.work / "evil"
    folder.mkdir(exist_ok=True)
    (folder / f"{EVIL}.py").write_text(
        f"from pathlib import Path\nPath({str(bench.marker)!r}).touch()\nclass Foo: pass\n"
    )
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))


def _craft_zips(out: Path, marker: Path) -> None:
    """Every policy zip with a pickle payload in its ``data`` and its ``policy.pth``."""
    rundir = RunDirectory(out)
    pickled = base64.b64encode(pickle.dumps(Payload(marker))).decode()
    weights = io.BytesIO()
    th.save({"weights": Payload(marker)}, weights)
    for path in [*rundir.policies.glob("*.zip"), rundir.best_policy]:
        with zipfile.ZipFile(path) as archive:
            members = {name: archive.read(name) for name in archive.namelist()}
        data = json.loads(members["data"])
        for value in data.values():
            if isinstance(value, dict) and ":serialized:" in value:
                value[":serialized:"] = pickled
        members["data"] = json.dumps(data).encode()
        members["policy.pth"] = weights.getvalue()
        with zipfile.ZipFile(path, "w") as archive:
            for name, content in members.items():
                archive.writestr(name, content)


def _craft_class(out: Path, marker: Path) -> None:
    """Every design record names a class of the module that leaves the marker."""
    rundir = RunDirectory(out)
    records = rundir.read_designs()
    rundir.designs.write_text(
        "".join(json.dumps({**r, "policy_class": f"{EVIL}:Foo"}) + "\n" for r in records)
    )


def _craft_env_id(out: Path, marker: Path) -> None:
    """The run's config names an env id of the module that leaves the marker."""
    rundir = RunDirectory(out)
    rundir.config.write_text(json.dumps({**rundir.read_config(), "env_id": f"{EVIL}:{HC}"}))


def row_crafted(bench: Bench) -> Row:
    row = Row("crafted pickle / class / env id / symlinks")
    _evil_module(bench)
    for label, craft, commands in [
        ("a pickle in the policy zips", _craft_zips, ("eval",)),
        ("policy_class naming a module", _craft_class, ("eval",)),
        ("env_id naming a module", _craft_env_id, ("eval", "export", "report")),
    ]:
        for command in commands:
            row.attempt(f"{label}: c2 {command}", lambda c=craft, m=command: _crafted(bench, c, m))
    for label, attr in [("checkpoints/episodes", "chunks"), ("the design table", "designs")]:
        row.attempt(
            f"{label} a symlink out of the run: c2 run --resume",
            lambda a=attr: _symlinked(bench, a),
        )
    row.attempt("a run folder that is a symlink: c2 bench report", lambda: _symlinked_run(bench))
    return row


def _crafted(bench: Bench, craft: Callable[[Path, Path], None], command: str) -> tuple[bool, str]:
    bench.marker.unlink(missing_ok=True)
    sys.modules.pop(EVIL, None)
    out = bench.copy("hc1", unfinish=False)
    craft(out, bench.marker)
    if command == "eval":
        code, err = c2(["eval", str(out), "--episodes", "1"])
    elif command == "export":
        code, err = c2(["export-dataset", str(out), str(out.parent / "datasets")])
    else:
        code, err = c2(["bench", "report", str(out.parent), "--no-plots"])
    ok = not bench.marker.exists() and EVIL not in sys.modules and "Traceback" not in err
    return ok, f"exit {code}: {err.strip()[-200:]}"


def _symlinked(bench: Bench, attr: str) -> tuple[bool, str]:
    out = bench.copy("hc1")
    path = getattr(RunDirectory(out), attr)
    outside = out.parent / f"outside-{attr}"
    shutil.move(path, outside)
    path.symlink_to(outside)
    before, outside_before = tree_snapshot(out), tree_snapshot(out.parent)
    code, err = c2([*run_args(out), "--resume"])
    ok = code == 2 and one_clean_line(err) and "outside the run directory" in err
    ok = ok and tree_snapshot(out) == before and tree_snapshot(out.parent) == outside_before
    return ok, f"exit {code}: {err}"


def _symlinked_run(bench: Bench) -> tuple[bool, str]:
    root = bench.fresh("symlinked-report")
    shutil.copytree(bench.reference("hc1"), root / HC / "c2" / "seed1")
    (root / HC / "c2" / "seed2").symlink_to(bench.reference("hc2"))
    return _listed(root, f"{HC}/c2/seed2")


# ----------------------------------------------------------------------------- leaderboard
def _listed(root: Path, run: str) -> tuple[bool, str]:
    """Whether ``c2 bench report ROOT`` lists ``run`` under Problems and ``--strict`` fails."""
    code, err = c2(["bench", "report", str(root), "--no-plots"])
    board = (root / "LEADERBOARD.md").read_text() if (root / "LEADERBOARD.md").exists() else ""
    problems = board[board.index("## Problems") :] if "## Problems" in board else ""
    strict, _ = c2(["bench", "report", str(root), "--no-plots", "--strict"])
    ok = code == 0 and run in problems and strict == 1 and "Traceback" not in err
    return ok, f"report exit {code}, strict exit {strict}; {err.strip()[-300:]}"


def _designs_edit(edit: Callable[[list[dict]], list[dict]]) -> Callable[[RunDirectory], None]:
    def damage(rundir: RunDirectory) -> None:
        records = edit([r.to_row() for r in rundir.read_designs()])
        rundir.designs.write_text("".join(json.dumps(r) + "\n" for r in records))

    return damage


def _json_edit(attr: str, **values: Any) -> Callable[[RunDirectory], None]:
    def damage(rundir: RunDirectory) -> None:
        path = getattr(rundir, attr)
        path.write_text(json.dumps({**json.loads(path.read_text()), **values}))

    return damage


def _rename_coordinate(records: list[dict]) -> list[dict]:
    first = records[0]["morph"]
    name = next(iter(first))
    return [{**records[0], "morph": {"no_such_part": first[name], **first}}, *records[1:]]


def _out_of_bounds(records: list[dict]) -> list[dict]:
    morph = dict(records[-1]["morph"])
    morph[next(iter(morph))] = 1e6
    return [*records[:-1], {**records[-1], "morph": morph}]


def _extra_iteration(records: list[dict]) -> list[dict]:
    return [*records, {**records[-1], "iteration": len(records)}]


def _torn_line(rundir: RunDirectory) -> None:
    lines = rundir.designs.read_text().splitlines(keepends=True)
    rundir.designs.write_text(lines[0][:40] + "\n" + "".join(lines[1:]))


def _nan_return(records: list[dict]) -> list[dict]:
    return [{**records[0], "eval_return": math.nan}, *records[1:]]


def row_leaderboard(bench: Bench) -> Row:
    row = Row("leaderboard: inconsistent run directories")
    place = f"{HC}/c2/seed2"
    cases: dict[str, Callable[[RunDirectory], None]] = {
        "complete, last iteration missing from the design table": _designs_edit(lambda r: r[:-1]),
        "training rows cut short": lambda d: d.episodes.write_text(
            "".join(d.episodes.read_text().splitlines(keepends=True)[:-1])
        ),
        "config names another env than its folder": _json_edit("config", env_id="C2Ant-v0"),
        "config names another method than its folder": _json_edit("config", method="random"),
        "config names another seed than its folder": _json_edit("config", seed=5),
        "summary names another seed": _json_edit("summary", seed=9),
        "a row of an iteration beyond design_iterations": _designs_edit(_extra_iteration),
        "unknown design coordinate names": _designs_edit(_rename_coordinate),
        "a design coordinate out of bounds": _designs_edit(_out_of_bounds),
        "a torn design line": _torn_line,
        "a non-finite eval return": _designs_edit(_nan_return),
        "config missing": lambda d: d.config.unlink(),
        "summary not JSON": lambda d: d.summary.write_text("{not json"),
        "a file that is a symlink out of the run": lambda d: (
            shutil.move(d.episodes, d.root.parent / "outside.csv"),
            d.episodes.symlink_to(d.root.parent / "outside.csv"),
        ),
        "a duplicate of a run in another folder": lambda d: shutil.copytree(
            d.root, d.root.parents[2] / "copy" / place
        ),
        "a return in the episode table edited": lambda d: _edit_episode_return(d.root),
        "an in-bounds design value edited": lambda d: _edit_design(_nudge_morph)(d.root),
        "a surrogate value edited": lambda d: _edit_design(_nudge_surrogate)(d.root),
        "a policy replaced by another": lambda d: _replace_policy(d.root),
    }
    for label, damage in cases.items():
        row.attempt(label, lambda d=damage: _inconsistent_report(bench, d, place))
    return row


def _inconsistent_report(
    bench: Bench, damage: Callable[[RunDirectory], Any], place: str
) -> tuple[bool, str]:
    root = bench.fresh("report")
    shutil.copytree(bench.reference("hc1"), root / HC / "c2" / "seed1")
    run = root / place
    shutil.copytree(bench.reference("hc2"), run)
    damage(RunDirectory(run))
    return _listed(root, place)


# ----------------------------------------------------------------------------- hostile --out
def _user_folder(root: Path) -> Path:
    """A folder of the user's, with names a run also writes and temp files of its own."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "notes.txt").write_text("mine")
    RunDirectory(root).designs.write_text("my own table\n")
    (root / "optuna.journal").write_text("my own study\n")
    (root / ".notes.txt.x1.tmp").write_text("an editor's temp file")
    for folder in ("checkpoints", "policies", "data"):
        (root / folder).mkdir(exist_ok=True)
        (root / folder / "mine.bin").write_bytes(b"\x00")
        (root / folder / ".draft.abc123.tmp").write_text("another temp file")
    return root


def _refused_unchanged(argv: list[str], watched: Path, expect: str) -> tuple[bool, str]:
    before = tree_snapshot(watched)
    code, err = c2(argv)
    ok = code == 2 and one_clean_line(err) and expect in err
    return ok and tree_snapshot(watched) == before, f"exit {code}: {err.strip()[-200:]}"


def _empty_out(bench: Bench) -> tuple[bool, str]:
    folder = _user_folder(bench.fresh("empty-out") / "cwd")
    cwd = Path.cwd()
    os.chdir(folder)
    try:
        return _refused_unchanged(_with_out(""), folder, "empty")
    finally:
        os.chdir(cwd)


def _with_out(out: str) -> list[str]:
    argv = run_args(Path("x"))
    argv[argv.index("--out") + 1] = out
    return argv


def _killed_before_config(bench: Bench) -> tuple[bool, str]:
    out = bench.fresh("killed-start") / "run"
    (out / "logs" / "session-0").mkdir(parents=True)
    (out / "optuna.journal").write_bytes(b"")
    (out / ".lock").write_text("99999999\n")  # what a kill -9 after the lock leaves
    code, err = c2([*run_args(out), "--resume"])
    ok = code == 2 and one_clean_line(err) and "without --resume" in err
    again, err2 = c2(run_args(out))
    ok = ok and again == 0 and results(out) == results(bench.reference("hc1"))
    ok = ok and not RunDirectory(out).lock_file.exists()
    return ok, f"--resume exit {code}: {err.strip()[-150:]}; again exit {again}: {err2[-150:]}"


def _nested_report(bench: Bench) -> tuple[bool, str]:
    from c2bench.leaderboard.reading import read_runs

    root = bench.fresh("nested-report")
    shutil.copytree(bench.reference("hc2"), root, dirs_exist_ok=True)  # `c2 run --out ROOT`
    shutil.copytree(bench.reference("hc1"), root / HC / "c2" / "seed1")
    runs, problems = read_runs(root)
    found = sorted(str(r.run_dir.relative_to(root)) for r in runs)
    return found == [".", f"{HC}/c2/seed1"] and not problems, f"runs {found}; {problems}"


def _eval_replaced(bench: Bench) -> tuple[bool, str]:
    out = bench.copy("hc1", unfinish=False)
    _replace_policy(out)
    last = len(RunDirectory(out).read_designs()) - 1
    code, err = c2(["eval", str(out), "--design", str(last)])
    return code == 0 and "not the policy the run saved" in err, f"exit {code}: {err[-200:]}"


def row_hostile_out(bench: Bench) -> Row:
    row = Row("hostile --out, nested runs, a replaced policy (issue 49)")
    user = lambda: _user_folder(bench.fresh("user") / "mine")  # noqa: E731
    row.attempt(
        "a folder of the user's",
        lambda: _refused_unchanged(run_args(f := user()), f, "not a run's"),
    )
    row.attempt(
        "a folder of the user's, --overwrite",
        lambda: _refused_unchanged([*run_args(f := user()), "--overwrite"], f, "not a run's"),
    )
    row.attempt("--out ''", lambda: _empty_out(bench))
    row.attempt(
        "an --out inside another run",
        lambda: _refused_unchanged(
            run_args((r := bench.copy("hc1", unfinish=False)) / "logs" / "x"), r, "inside the run"
        ),
    )
    row.attempt(
        "an --out around another run",
        lambda: _refused_unchanged(
            run_args((r := bench.copy("hc1", unfinish=False)).parent), r.parent, "run folders"
        ),
    )
    row.attempt("a start killed before its config", lambda: _killed_before_config(bench))
    row.attempt("a report of nested runs", lambda: _nested_report(bench))
    row.attempt("c2 eval of a replaced policy", lambda: _eval_replaced(bench))
    return row


# ----------------------------------------------------------------------------- signals
def _wait_for(path: Path, proc: subprocess.Popen, seconds: float = 120) -> bool:
    deadline = time.time() + seconds
    while time.time() < deadline and proc.poll() is None:
        if path.exists():
            return True
        time.sleep(0.005)
    return False


def _signalled(
    bench: Bench, wait_for: str, signals: tuple[int, ...], expect: str = ""
) -> tuple[bool, str]:
    """``c2 run``, ``signals`` sent once ``wait_for`` appears: exit 130 (or 0 where the run had
    completed), no traceback, no ``.lock``; then the command it prints completes the run."""
    out = bench.fresh("signal") / "run"
    proc = c2_process(run_args(out))
    seen = _wait_for(out / wait_for, proc)
    for k, signum in enumerate(signals):
        time.sleep(0.02 if k else 0.0)  # two signals, not one the OS merges
        proc.send_signal(signum)
    _, err = proc.communicate(timeout=600)
    code = proc.returncode
    ok = code in (0, 130) and "Traceback" not in err and not (out / ".lock").exists()
    ok = ok and expect in err if seen and code == 130 else ok
    detail = f"saw {wait_for}: {seen}; exit {code}: {err.strip()[-200:]}"
    if code == 130:
        again = run_args(out) + ([] if "run the same command again" in err else ["--resume"])
        code2, err2 = c2(again)
        ok = ok and code2 == 0
        detail += f"; then exit {code2} {err2.strip()[-100:]}"
    return ok and results(out) == results(bench.reference("hc1")), detail


def row_signals(bench: Bench) -> Row:
    row = Row("signals: Ctrl-C twice, while starting or finishing (issue 49)")
    INT, TERM = signal.SIGINT, signal.SIGTERM  # noqa: N806
    cases = {
        "SIGINT then SIGINT at once": (
            RunDirectory(".").episodes.name,
            (INT, INT),
            "twice: stopped at once",
        ),
        "SIGINT after the lock, before the run": (".lock", (INT,), ""),
        "SIGTERM after the lock, before the run": (".lock", (TERM,), ""),
        "SIGTERM while writing the summary": ("best_design.xml", (TERM,), ""),
        "SIGINT twice while writing the summary": ("best_design.xml", (INT, INT), ""),
    }
    for label, (wait_for, signals, expect) in cases.items():
        row.attempt(label, lambda w=wait_for, s=signals, e=expect: _signalled(bench, w, s, e))
    return row


# ----------------------------------------------------------------------------- main
ROWS = {
    "bad-designs": row_bad_designs,
    "actions": row_extreme_actions,
    "kill": row_kill_and_resume,
    "concurrent": row_concurrent_starts,
    "corruption": row_corruption,
    "crafted": row_crafted,
    "leaderboard": row_leaderboard,
    "hostile-out": row_hostile_out,
    "signals": row_signals,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, default=None, help="work folder (default: a temp)")
    parser.add_argument("--kills", type=int, default=3, help="kill -9 trials (default 3)")
    parser.add_argument("--trials", type=int, default=1, help="concurrent-start trials")
    parser.add_argument("--only", action="append", choices=list(ROWS), help="rows to run")
    parser.add_argument("--show", type=int, default=3, help="failures shown per row")
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    work = args.work or Path(tempfile.mkdtemp(prefix="c2-reliability-"))
    work.mkdir(parents=True, exist_ok=True)
    bench = Bench(work, args.kills, args.trials)
    all_held = True
    print(f"{'row':<62} {'tried':>6} / {'held':<6} seconds")
    for name in args.only or list(ROWS):
        start = time.perf_counter()
        try:
            row = ROWS[name](bench)
        except Exception as err:  # noqa: BLE001 - a crashed row is reported, the rest run
            row = Row(name)
            row.case("the row itself", False, f"{type(err).__name__}: {err}")
        seconds = time.perf_counter() - start
        all_held &= row.held == row.tried
        print(f"{row.name:<62} {row.tried:>6} / {row.held:<6} {seconds:.0f}", flush=True)
        for failure in row.failures[: args.show]:
            print(f"    NOT HELD {failure}", flush=True)
    if args.work is None:
        shutil.rmtree(work, ignore_errors=True)
    print("every row holds" if all_held else "some rows do not hold")
    return 0 if all_held else 1


if __name__ == "__main__":
    sys.exit(main())
