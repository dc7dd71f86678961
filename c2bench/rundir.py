"""The run directory: the one owner of its file format.

=============================  ==========================================================
``config.json``                the full resolved :class:`~c2algos.codesign.RunConfig`
``designs.jsonl``              one JSON object per finished design iteration
``episodes.csv``               one row per training episode (:data:`EPISODE_COLUMNS`)
``optuna.journal``             the Optuna studies (``optuna-dashboard optuna.journal``)
``logs/session-K/``            SB3 logger output (CSV, TensorBoard when installed) per launch
``checkpoints/state.pt``       the loop's state (tensors and plain values) and what it covers
``checkpoints/state.pt.sha256``  its SHA-256, written before it
``checkpoints/state.prev.pt``  the previous good checkpoint (and its ``.sha256``)
``checkpoints/episodes/``      one ``.npz`` of transitions per training episode
``policies/iteration-NNN.zip``  the SB3 individual policy after each design iteration
``best_individual.zip``        a copy of the best design's policy
``best_design.*``              the best design exported by the env (MJCF or URDF)
``eval_return.png``            evaluation return and surrogate per design iteration
``beta.png``                   the adaptive BC weight per training episode
``probe.jsonl``                the surrogate probe (option ``probe_designs``): one JSON object
                               per design iteration, the probe designs' surrogate scores and
                               zero-shot returns of the population policy
``summary.json``               written last: ``status: complete`` and the best design
``.lock``                      held (``flock``) by the process that runs the directory
=============================  ==========================================================

Every file is written through a temp file and a rename, so a kill -9 leaves either the old or
the new version. Keeping the previous checkpoint takes two renames (``state.pt`` and its hash
file); resuming completes a rotation that a kill cut between them. A checkpoint records how
many table rows and which episode chunks (with their SHA-256) it covers; resuming truncates the
tables to that, verifies the chunks, and falls back to the previous checkpoint when the newest
fails its hash.

Trust: checkpoints are read with ``torch.load(weights_only=True)``, which executes no code, but
``best_individual.zip`` is an SB3 zip whose loading unpickles Python objects. Load models only
from runs you made, as SB3 and Optuna say of their own files.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import optuna

EPISODE_COLUMNS = ("iteration", "episode", "return", "length", "beta", "collector")
DESIGN_KEYS = ("iteration", "morph", "source", "eval_return")


class RunDataError(ValueError):
    """A run directory's file is missing, malformed or fails its integrity check."""


class RunLockedError(RuntimeError):
    """Another process holds the run directory."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` through a temp file + rename (normal permissions: 0666 minus umask)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o666 & ~_umask())
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class RunDirectory:
    """Paths and I/O of one run directory (see the module docstring for the layout)."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)
        self.config = self.root / "config.json"
        self.designs = self.root / "designs.jsonl"
        self.episodes = self.root / "episodes.csv"
        self.study = self.root / "optuna.journal"
        self.checkpoint = self.root / "checkpoints" / "state.pt"
        self.previous_checkpoint = self.root / "checkpoints" / "state.prev.pt"
        self.chunks = self.root / "checkpoints" / "episodes"
        self.policies = self.root / "policies"
        self.best_policy = self.root / "best_individual.zip"
        self.plot = self.root / "eval_return.png"
        self.beta_plot = self.root / "beta.png"
        self.summary = self.root / "summary.json"
        self.probe = self.root / "probe.jsonl"
        self.lock_file = self.root / ".lock"

    def exists(self) -> bool:
        return self.config.exists()

    def study_storage(self) -> optuna.storages.BaseStorage:
        """The run's Optuna storage: a journal file, which takes a study in one append where
        SQLite commits a transaction per trial (about 1 s per search on these disks)."""
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        return JournalStorage(JournalFileBackend(str(self.study)))

    def log_dir(self) -> Path:
        """A fresh ``logs/session-K`` per launch (SB3's CSV writer truncates existing files)."""
        k = 0
        while (self.root / "logs" / f"session-{k}").exists():
            k += 1
        return self.root / "logs" / f"session-{k}"

    # ------------------------------------------------------------------ lock
    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the directory for this process (an advisory ``flock`` on ``.lock``).

        Raises:
            RunLockedError: another live process holds it (its PID is in the message).
        """
        self.root.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.lock_file, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
                raise RunLockedError(
                    f"{self.root} is in use by another process (PID {holder}); wait for it "
                    "to finish or stop it"
                ) from None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            yield
        finally:
            os.close(fd)  # releases the lock

    def remove_stray_temps(self) -> list[Path]:
        """Delete temp files left by a kill between a temp write and its rename."""
        stray = [p for p in self.root.rglob(".*.tmp") if p.is_file()]
        for path in stray:
            path.unlink()
        return stray

    # ------------------------------------------------------------------ config, summary
    def write_config(self, config: dict[str, Any]) -> None:
        atomic_write_text(self.config, json.dumps(config, indent=2) + "\n")

    def read_config(self) -> dict[str, Any]:
        return self._read_json(self.config)

    def write_summary(self, summary: dict[str, Any]) -> None:
        atomic_write_text(self.summary, json.dumps(summary, indent=2, default=float) + "\n")

    def read_summary(self) -> dict[str, Any] | None:
        """The summary, or ``None`` while the run is unfinished (no file yet)."""
        return self._read_json(self.summary) if self.summary.exists() else None

    def is_complete(self) -> bool:
        try:
            summary = self.read_summary()
        except RunDataError:
            return False
        return summary is not None and summary.get("status") == "complete"

    @staticmethod
    def _read_json(path: Path) -> dict[str, Any]:
        try:
            value = json.loads(path.read_text())
        except FileNotFoundError:
            raise RunDataError(f"{path}: missing") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise RunDataError(f"{path}: not valid JSON ({err})") from None
        if not isinstance(value, dict):
            raise RunDataError(f"{path}: expected a JSON object, got {type(value).__name__}")
        return value

    # ------------------------------------------------------------------ tables
    def append_design(self, record: dict[str, Any]) -> None:
        with self.designs.open("a") as f:
            f.write(json.dumps(record) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def read_designs(self) -> list[dict[str, Any]]:
        """Every design record, checked: one JSON object per line with consecutive
        iterations from 0 and the keys of :data:`DESIGN_KEYS`.

        Raises:
            RunDataError: naming the file, the line and what is wrong with it.
        """
        if not self.designs.exists():
            return []
        records = []
        for n, line in enumerate(self.designs.read_text().splitlines(), start=1):
            where = f"{self.designs}:{n}"
            try:
                record = json.loads(line)
            except json.JSONDecodeError as err:
                raise RunDataError(f"{where}: malformed line ({err})") from None
            if not isinstance(record, dict) or not all(k in record for k in DESIGN_KEYS):
                raise RunDataError(f"{where}: a design record needs the keys {DESIGN_KEYS}")
            if record["iteration"] != len(records):
                raise RunDataError(
                    f"{where}: iteration {record['iteration']!r}, expected {len(records)}"
                )
            records.append(record)
        return records

    def append_probe(self, record: dict[str, Any]) -> None:
        """Append one design iteration's probe record (see :func:`read_probe`)."""
        with self.probe.open("a") as f:
            f.write(json.dumps(record) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def read_probe(self) -> list[dict[str, Any]]:
        """The surrogate probe's records, one per design iteration, in order: each
        ``{"iteration": i, "designs": [{"morph", "score", "return", "discounted_return"}, ...]}``;
        ``[]`` for a run made without the probe.

        Raises:
            RunDataError: naming the file and line of a malformed record.
        """
        if not self.probe.exists():
            return []
        records = []
        for n, line in enumerate(self.probe.read_text().splitlines(), start=1):
            try:
                record = json.loads(line)
            except json.JSONDecodeError as err:
                raise RunDataError(f"{self.probe}:{n}: malformed line ({err})") from None
            if not isinstance(record, dict) or not isinstance(record.get("designs"), list):
                raise RunDataError(f"{self.probe}:{n}: a probe record needs 'iteration', 'designs'")
            records.append(record)
        return records

    def append_episode(self, row: dict[str, Any]) -> None:
        new = not self.episodes.exists()
        with self.episodes.open("a", newline="") as f:
            writer = csv.writer(f)
            if new:
                writer.writerow(EPISODE_COLUMNS)
            writer.writerow(["" if row.get(c) is None else row[c] for c in EPISODE_COLUMNS])

    def read_episodes(self) -> list[dict[str, Any]]:
        """Every training-episode row, typed; ``RunDataError`` for a malformed row."""
        if not self.episodes.exists():
            return []
        with self.episodes.open(newline="") as f:
            rows = list(csv.DictReader(f))
        typed = []
        for n, row in enumerate(rows, start=2):
            try:
                typed.append(
                    {
                        "iteration": int(row["iteration"]),
                        "episode": int(row["episode"]),
                        "return": float(row["return"]),
                        "length": int(row["length"]),
                        "beta": float(row["beta"]) if row.get("beta") else None,
                        "collector": row.get("collector") or "individual",
                    }
                )
            except (KeyError, TypeError, ValueError) as err:
                raise RunDataError(f"{self.episodes}:{n}: malformed row ({err})") from None
        return typed

    def _truncate_lines(self, path: Path, keep: int) -> None:
        if keep == 0:
            path.unlink(missing_ok=True)
        elif path.exists():
            lines = path.read_text().splitlines(keepends=True)
            if len(lines) != keep:
                if len(lines) < keep:
                    raise RunDataError(f"{path}: {len(lines)} lines, the checkpoint covers {keep}")
                atomic_write_text(path, "".join(lines[:keep]))
        else:
            raise RunDataError(f"{path}: missing, the checkpoint covers {keep} lines")

    def policy_path(self, iteration: int) -> Path:
        return self.policies / f"iteration-{iteration:03d}.zip"

    # ------------------------------------------------------------------ transitions
    def chunk_path(self, iteration: int, episode: int) -> Path:
        return self.chunks / f"it{iteration:04d}_ep{episode:05d}.npz"

    def save_chunk(self, iteration: int, episode: int, chunk: dict[str, np.ndarray]) -> str:
        """Write one episode's transitions; returns the file's SHA-256."""
        buffer = io.BytesIO()
        np.savez(buffer, **chunk)
        data = buffer.getvalue()
        atomic_write_bytes(self.chunk_path(iteration, episode), data)
        return _sha256(data)

    def remove_stale_chunks(self, manifest: dict[str, str]) -> None:
        """Delete the chunks a checkpoint does not cover (written after it)."""
        for path in self.chunks.glob("it*_ep*.npz"):
            if path.name not in manifest:
                path.unlink()

    def load_chunks(self, manifest: dict[str, str]) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        """Yield ``(iteration, chunk)`` of every chunk in ``manifest`` (name -> SHA-256), in
        order, each verified against its hash."""
        for name in sorted(manifest):
            path = self.chunks / name
            try:
                data = path.read_bytes()
            except FileNotFoundError:
                raise RunDataError(
                    f"{path}: missing episode chunk; the run cannot resume"
                ) from None
            if _sha256(data) != manifest[name]:
                raise RunDataError(f"{path}: episode chunk fails its SHA-256; cannot resume")
            with np.load(io.BytesIO(data)) as npz:
                yield int(name[2:6]), {k: npz[k] for k in npz.files}

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self, state: dict[str, Any], coverage: dict[str, Any]) -> None:
        """Write ``state`` and what it ``covers`` (table rows, chunk manifest); keep the
        previous good checkpoint. The hash file is written before the checkpoint, so a kill
        between the two leaves a hash with no file (no checkpoint), never an unhashed file."""
        import torch as th  # here, so that reading tables (the leaderboard) needs no torch

        buffer = io.BytesIO()
        th.save({"state": state, "coverage": coverage}, buffer)
        data = buffer.getvalue()
        if self._verified_bytes(self.checkpoint) is not None:
            # Two renames, not one: a kill between them is repaired by _finish_rotation.
            for suffix in ("", ".sha256"):
                os.replace(f"{self.checkpoint}{suffix}", f"{self.previous_checkpoint}{suffix}")
        atomic_write_text(Path(f"{self.checkpoint}.sha256"), _sha256(data) + "\n")
        atomic_write_bytes(self.checkpoint, data)

    def _finish_rotation(self) -> None:
        """Complete a rotation that a kill cut between its two renames: ``state.pt`` already
        moved to ``state.prev.pt``, its hash file still ``state.pt.sha256``. Then the previous
        checkpoint is the newest, and its hash moves beside it."""
        digest = Path(f"{self.checkpoint}.sha256")
        if self.checkpoint.exists() or not digest.exists() or not self.previous_checkpoint.exists():
            return
        data = self.previous_checkpoint.read_bytes()
        if _sha256(data) == digest.read_text().strip():
            os.replace(digest, f"{self.previous_checkpoint}.sha256")

    @staticmethod
    def _verified_bytes(path: Path) -> bytes | None:
        try:
            data = path.read_bytes()
            digest = Path(f"{path}.sha256").read_text().strip()
        except OSError:
            return None
        return data if _sha256(data) == digest else None

    def load_checkpoint(self) -> tuple[dict[str, Any], dict[str, Any], str | None] | None:
        """``(state, coverage, warning)`` of the newest checkpoint that verifies, or ``None``
        when there is none yet. ``warning`` says when the previous one had to be used.

        Raises:
            RunDataError: checkpoints exist but none verifies and loads.
        """
        import torch as th

        self._finish_rotation()
        candidates = [p for p in (self.checkpoint, self.previous_checkpoint) if p.exists()]
        if not candidates:
            return None
        problems = []
        for path in candidates:
            data = self._verified_bytes(path)
            if data is None:
                problems.append(f"{path.name} fails its SHA-256 check")
                continue
            try:
                loaded = th.load(io.BytesIO(data), weights_only=True)
            except Exception as err:  # noqa: BLE001 - any unreadable checkpoint falls back
                problems.append(f"{path.name} does not load ({type(err).__name__})")
                continue
            warning = f"{'; '.join(problems)}: resuming from {path.name}" if problems else None
            return loaded["state"], loaded["coverage"], warning
        raise RunDataError(f"{self.root}: no usable checkpoint ({'; '.join(problems)})")

    def restore_tables(self, coverage: dict[str, Any]) -> None:
        """Truncate ``designs.jsonl``, ``probe.jsonl`` (a record per design row) and
        ``episodes.csv`` to what a checkpoint covers."""
        self._truncate_lines(self.designs, coverage["design_rows"])
        if self.probe.exists():
            self._truncate_lines(self.probe, coverage["design_rows"])
        episode_rows = coverage["episode_rows"]
        self._truncate_lines(self.episodes, episode_rows + 1 if episode_rows else 0)

    def start_over(self) -> None:
        """Forget every result of a run that has no checkpoint yet (its config stays)."""
        for path in (
            self.designs,
            self.probe,
            self.episodes,
            self.study,
            self.best_policy,
            self.summary,
        ):
            path.unlink(missing_ok=True)
        for folder in (self.root / "checkpoints", self.policies):
            shutil.rmtree(folder, ignore_errors=True)


def finite(value: Any) -> bool:
    """Whether ``value`` is a finite real number (for checks of table values)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
