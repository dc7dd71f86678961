"""The run directory: the one owner of its file format.

================================  ==========================================================
``config.json``                   the full resolved config and its profile's labels
                                  (:class:`~c2bench.run_settings.RunSettings`)
``identity.json``                 the run's creation id and torch thread count, written
                                  once with ``config.json``; a branched run's also says
                                  from what (``branched_from``, see :meth:`RunDirectory.branch`)
``designs.jsonl``                 one JSON object per finished design iteration
                                  (:class:`~c2algos.codesign.records.DesignRecord`)
``episodes.csv``                  one row per training episode
                                  (:class:`~c2algos.codesign.records.EpisodeRecord`)
``optuna.journal``                the Optuna studies (``optuna-dashboard optuna.journal``)
``logs/session-K/``               SB3 logger output (CSV, TensorBoard when installed) per launch
``checkpoints/state.pt``          the loop's state (tensors and plain values), what it covers
                                  and the run's identity
``checkpoints/state.pt.sha256``   its SHA-256, written before it
``checkpoints/state.prev.pt``     the previous good checkpoint (and its ``.sha256``)
``checkpoints/episodes/``         one ``.npz`` of transitions per training episode
``policies/iteration-NNN.zip``    the SB3 individual policy after each design iteration
``best_individual.zip``           a copy of the best design's policy
``best_design.*``                 the best design exported by the env (MJCF or URDF)
``eval_return.png``               evaluation return and surrogate per design iteration
``beta.png``                      the adaptive BC weight per training episode
``probe.jsonl``                   the surrogate probe (option ``probe_designs``): one JSON object
                                  per design iteration, the probe designs' surrogate scores and
                                  zero-shot returns of the population policy
                                  (:class:`~c2algos.codesign.records.ProbeRecord`)
``summary.json``                  written last: ``status: complete``, the best design and the
                                  tables' and policies' hashes (``integrity``)
                                  (:class:`~c2algos.codesign.records.SummaryRecord`)
``bench.log``                     a sweep's (``c2 bench run``) stdout and stderr of this run
``.lock``                         held (``flock``) by the process that runs the directory;
                                  removed when it ends
================================  ==========================================================

The rows' fields are defined once, in :mod:`c2algos.codesign.records`: this class writes a
record with its ``to_row()`` and reads one back with its ``from_row()``, which checks it.

Every file is written through a temp file and a rename, so a kill -9 leaves either the old or
the new version; tables are appended a line at a time, with ``\\n`` line ends. Keeping the
previous checkpoint takes two renames (``state.pt`` and its hash file); resuming completes a
rotation that a kill cut between them.

A checkpoint carries the run's identity (:meth:`RunDirectory.identity`: env id, method, seed,
the SHA-256 of the rest of the config and the creation id of ``identity.json``; the checkpoint
holds that rest itself, which is hashed as the reading version resolves it) and what it
covers: how many table rows and which episode chunks, with their SHA-256. Resuming happens in
two steps: :meth:`RunDirectory.load_checkpoint` and :meth:`RunDirectory.verify_coverage` read
and check everything (identity, hashes, every covered line and chunk, the policies the design
rows name) without changing a byte, and only then :meth:`RunDirectory.restore` truncates the
tables to what the checkpoint covers and deletes what it does not.

Branching (:meth:`RunDirectory.branch`, what ``c2 bench run --share-prefixes`` does): a new run
directory made from another run's newest checkpoint, for a run of another config whose records
up to that checkpoint are the same (two methods' shared initial-design phase,
:mod:`c2bench.leaderboard.prefixes`). The covered lines of the tables, the covered chunks and
policies and ``best_individual.zip`` are copied byte for byte; the new run gets its own
``config.json`` and a fresh ``identity.json`` whose ``branched_from`` names the source (its
path relative to the new run, run id, method, the rows and the SHA-256 of the checkpoint
branched from), and the checkpoint's state and coverage are written again under the new run's
identity: the one place a checkpoint is re-stamped, explicitly, never on a resume (a resume
still refuses a checkpoint of another run). ``optuna.journal`` (derived, rebuilt from
``designs.jsonl``), ``logs/`` and ``bench.log`` are not copied. The new directory is built
beside its place and renamed into it, so a kill leaves either no branch or the whole one.

Every path the class reads, writes or deletes is resolved first, and one that leads outside
the run directory (a symbolic link) is refused with :class:`RunDataError`;
:meth:`RunDirectory.check_contained` checks the whole tree at once.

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
import re
import shutil
import tempfile
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import optuna

from c2algos.codesign.records import (
    RUN_KEYS,
    DesignRecord,
    EpisodeRecord,
    ProbeRecord,
    RecordError,
    SummaryRecord,
)

EPISODE_COLUMNS = EpisodeRecord.keys_of()
IDENTITY_KEYS = (*RUN_KEYS, "config_sha256", "run_id")
# Config keys named in the identity itself, and those that may differ between launches.
_NAMED_KEYS, LAUNCH_KEYS = RUN_KEYS, ("device",)
BENCH_LOG = "bench.log"  # written by the sweep runner, beside the run's own files
_CHUNK_NAME = re.compile(r"it(\d{4})_ep(\d{5})\.npz")
# What a run writes, by folder: nothing else in a run directory is ever deleted, and a fresh
# run starts only in a folder that holds nothing else (see RunDirectory.foreign_entries).
RUN_FILES = (
    "config.json",
    "identity.json",
    "designs.jsonl",
    "episodes.csv",
    "optuna.journal",
    "best_individual.zip",
    "probe.jsonl",
    "summary.json",
    BENCH_LOG,
    ".lock",
)
RUN_FOLDERS = ("checkpoints", "policies", "logs")
_RUN_FILE_PATTERN = re.compile(r"best_design\.[A-Za-z0-9]+|[A-Za-z0-9_.-]+\.png")
_CHECKPOINT_FILES = ("state.pt", "state.pt.sha256", "state.prev.pt", "state.prev.pt.sha256")
_POLICY_NAME = re.compile(r"iteration-\d{3,}\.zip")
_SESSION_NAME = re.compile(r"session-\d+")
_TEMP_RANDOM = re.compile(r"[A-Za-z0-9_]+")  # tempfile.mkstemp's random part


class RunDataError(ValueError):
    """A run directory's file is missing, malformed, fails its integrity check, belongs to
    another run or leads outside the directory."""


class RunLockedError(RuntimeError):
    """Another process holds the run directory."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def naming(path: Path | str) -> Iterator[None]:
    """An ``OSError`` without a file name (a write or fsync on a full disk) re-raised naming
    ``path``, so that the one-line error says which file could not be written."""
    try:
        yield
    except OSError as err:
        if err.filename is not None or err.errno is None:
            raise
        raise OSError(err.errno, err.strerror or str(err), str(path)) from err


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` through a temp file + rename (normal permissions: 0666 minus umask)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with naming(path), os.fdopen(fd, "wb") as f:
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


def chain_sha256(lines: list[str], digest: str = "") -> str:
    """The SHA-256 chained over ``lines`` (each without its line end), from ``digest``: a
    table's hash grows one append at a time (``chain_sha256([line], previous)``), and equals
    the chain over the whole table read back. ``""`` for no lines."""
    for line in lines:
        digest = _sha256(f"{digest}\n{line}".encode())
    return digest


def file_sha256(path: Path | str) -> str:
    """The SHA-256 of a file's bytes."""
    return _sha256(Path(path).read_bytes())


def temp_of(name: str) -> tuple[str, ...]:
    """The file names whose temp file (``atomic_write_bytes``'s ``.NAME.XXXXXXXX.tmp``, a
    policy's ``.NAME.tmp``) ``name`` may be; ``()`` for a name that is no temp file."""
    if not (name.startswith(".") and name.endswith(".tmp")) or len(name) < 6:
        return ()
    inner = name[1:-4]
    stem, _, random_part = inner.rpartition(".")
    return (inner, stem) if stem and _TEMP_RANDOM.fullmatch(random_part) else (inner,)


def _owned(name: str, is_dir: bool, files: Callable[[str], bool], folders: tuple[str, ...]) -> bool:
    if is_dir:
        return name in folders
    return files(name) or any(files(n) for n in temp_of(name))


def is_run_folder(path: Path | str) -> bool:
    """Whether ``path`` holds a run of ours: an ``identity.json``, or a ``config.json`` that is
    a JSON object naming an ``env_id`` and a ``method`` (read only when under 1 MB)."""
    path = Path(path)
    if (path / "identity.json").is_file():
        return True
    config = path / "config.json"
    try:
        if not config.is_file() or config.stat().st_size > 2**20:
            return False
        value = json.loads(config.read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(value, dict) and "env_id" in value and "method" in value


def _settings(config: dict[str, Any]) -> dict[str, Any]:
    """A saved config without the keys the identity names and the launch keys."""
    return {k: v for k, v in config.items() if k not in (*_NAMED_KEYS, *LAUNCH_KEYS)}


def _resolved(settings: dict[str, Any]) -> dict[str, Any]:
    """:func:`_settings` of a saved config, each key it predates filled with what that run did
    (its legacy value, else its default): how this version reads a config of any version."""
    from c2algos.codesign.config import saved_values

    return _settings(saved_values(settings))


def config_sha256(config: dict[str, Any]) -> str:
    """The SHA-256 (canonical JSON) of a saved config as resolved today, without the keys the
    identity names and the launch keys: equal for two configs that ran the same."""
    return _sha256(json.dumps(_resolved(config), sort_keys=True, default=str).encode())


class RunDirectory:
    """Paths and I/O of one run directory (see the module docstring for the layout)."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)
        self.config = self.root / "config.json"
        self.identity_file = self.root / "identity.json"
        self.designs = self.root / "designs.jsonl"
        self.episodes = self.root / "episodes.csv"
        self.study = self.root / "optuna.journal"
        self.checkpoint = self.root / "checkpoints" / "state.pt"
        self.previous_checkpoint = self.root / "checkpoints" / "state.prev.pt"
        self.chunks = self.root / "checkpoints" / "episodes"
        self.policies = self.root / "policies"
        self.logs = self.root / "logs"
        self.best_policy = self.root / "best_individual.zip"
        self.plot = self.root / "eval_return.png"
        self.beta_plot = self.root / "beta.png"
        self.summary = self.root / "summary.json"
        self.probe = self.root / "probe.jsonl"
        self.bench_log = self.root / BENCH_LOG
        self.lock_file = self.root / ".lock"
        self._identity: dict[str, Any] | None = None
        self._saved_settings: dict[str, Any] = {}

    def exists(self) -> bool:
        return self.config.exists()

    # ------------------------------------------------------------------ containment
    def _inside(self, path: Path) -> Path:
        """``path`` itself, after checking that it resolves inside the run directory.

        Raises:
            RunDataError: it leads outside (through a symbolic link).
        """
        root, resolved = self.root.resolve(), path.resolve()
        if resolved != root and root not in resolved.parents:
            raise RunDataError(
                f"{path} leads outside the run directory {self.root} (to {resolved}); "
                "refusing to use it"
            )
        return path

    def check_contained(self, within: Path | str | None = None) -> None:
        """Check that no file or folder of the run leads outside it (symbolic links included)
        and, with ``within``, that the run folder itself lies inside ``within`` without a
        link on the way (how the leaderboard checks the runs it finds).

        Raises:
            RunDataError: naming the first path that leads elsewhere.
        """
        if within is not None:
            within = Path(within)
            expected = within.resolve() / self.root.relative_to(within)
            if self.root.resolve() != expected:
                raise RunDataError(
                    f"{self.root} is a symbolic link (to {self.root.resolve()}), not a run "
                    f"folder inside {within}"
                )
        for folder, subfolders, files in os.walk(self.root):  # links are listed, not followed
            for name in (*subfolders, *files):
                if os.path.islink(os.path.join(folder, name)):
                    self._inside(Path(folder) / name)

    # ------------------------------------------------------------------ names
    def policy_path(self, iteration: int) -> Path:
        """An iteration's policy zip (checked to lie inside the run directory)."""
        return self._inside(self.policies / f"iteration-{iteration:03d}.zip")

    def best_design_path(self, suffix: str) -> Path:
        """Where the best design is exported (``suffix``: the env's, ``.xml`` or ``.urdf``)."""
        return self._inside(self.root / f"best_design{suffix}")

    def chunk_path(self, iteration: int, episode: int) -> Path:
        """An episode's transitions file (checked to lie inside the run directory)."""
        return self._inside(self.chunks / f"it{iteration:04d}_ep{episode:05d}.npz")

    @staticmethod
    def chunk_key(name: str) -> tuple[int, int]:
        """``(iteration, episode)`` of an episode chunk's file name (see :meth:`chunk_path`).

        Raises:
            RunDataError: the name is not a chunk's.
        """
        match = _CHUNK_NAME.fullmatch(Path(name).name)
        if match is None:
            raise RunDataError(f"{name!r} is not an episode chunk's name (itIIII_epEEEEE.npz)")
        return int(match[1]), int(match[2])

    def study_storage(self) -> optuna.storages.BaseStorage:
        """The run's Optuna storage: a journal file, which takes a study in one append where
        SQLite commits a transaction per trial (about 1 s per search on these disks)."""
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        try:
            return JournalStorage(JournalFileBackend(str(self._inside(self.study))))
        except Exception as err:  # noqa: BLE001 - Optuna reading a damaged journal
            raise RunDataError(
                f"{self.study}: unreadable ({type(err).__name__}: {err}); it holds only the "
                "studies for optuna-dashboard: move it away and start again"
            ) from None

    def log_dir(self) -> Path:
        """A fresh ``logs/session-K`` per launch (SB3's CSV writer truncates existing files)."""
        k = 0
        while (self.logs / f"session-{k}").exists():
            k += 1
        return self._inside(self.logs / f"session-{k}")

    # ------------------------------------------------------------------ lock
    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the directory for this process (an advisory ``flock`` on ``.lock``, which
        holds the PID and is removed on release, so a finished run leaves no ``.lock``).

        Raises:
            RunLockedError: another live process holds it (its PID is in the message).
        """
        self.root.mkdir(parents=True, exist_ok=True)
        path = self._inside(self.lock_file)
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
                os.close(fd)
                raise RunLockedError(
                    f"{self.root} is in use by another process (PID {holder}); wait for it "
                    "to finish or stop it"
                ) from None
            try:  # the file may have been removed by its last holder since we opened it
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            yield
        finally:
            path.unlink(missing_ok=True)  # while still held: no other process uses it yet
            os.close(fd)  # releases the lock

    def _own_entries(self) -> Iterator[tuple[Path, bool]]:
        """``(path, ours)`` of every entry of the run directory and of the run's own folders
        (``logs/``' sessions are not entered: SB3 writes them, and they are never deleted)."""
        top = lambda n: n in RUN_FILES or _RUN_FILE_PATTERN.fullmatch(n) is not None  # noqa: E731
        layout: list[tuple[Path, Callable[[str], bool], tuple[str, ...]]] = [
            (self.root, top, RUN_FOLDERS),
            (self.root / "checkpoints", _CHECKPOINT_FILES.__contains__, ("episodes",)),
            (self.chunks, lambda n: _CHUNK_NAME.fullmatch(n) is not None, ()),
            (self.policies, lambda n: _POLICY_NAME.fullmatch(n) is not None, ()),
            (self.logs, lambda n: False, ()),
        ]
        for folder, files, folders in layout:
            if folder != self.root and (folder.is_symlink() or not folder.is_dir()):
                continue
            if folder == self.logs:
                folders = tuple(
                    e.name for e in os.scandir(folder) if _SESSION_NAME.fullmatch(e.name)
                )
            for entry in sorted(os.scandir(folder), key=lambda e: e.name):
                is_dir = entry.is_dir(follow_symlinks=False)
                yield Path(entry.path), _owned(entry.name, is_dir, files, folders)

    def foreign_entries(self) -> list[Path]:
        """The files and folders here that no run writes (the user's), relative to the run
        directory; ``[]`` for a folder that does not exist."""
        if not self.root.is_dir():
            return []
        return [p.relative_to(self.root) for p, ours in self._own_entries() if not ours]

    def remove_stray_temps(self) -> list[Path]:
        """Delete the temp files of the run's own files left by a kill between a temp write
        and its rename (nothing else: another temp file here is not the run's)."""
        stray = [p for p, ours in self._own_entries() if ours and temp_of(p.name) and p.is_file()]
        for path in stray:
            self._inside(path).unlink()
        return stray

    # ------------------------------------------------------------------ config, identity
    def create(
        self,
        config: dict[str, Any],
        torch_threads: int | None = None,
        branched_from: dict[str, Any] | None = None,
    ) -> None:
        """Start a run here: a fresh creation id (``identity.json``, with the torch thread
        count the run starts with, see :meth:`torch_threads`, and for a branch what it was
        branched from, see :meth:`branch`), then ``config.json``."""
        created = datetime.now(timezone.utc).isoformat(timespec="seconds")
        record: dict[str, Any] = {"run_id": uuid.uuid4().hex, "created": created}
        if torch_threads is not None:
            record["torch_threads"] = torch_threads
        if branched_from is not None:
            record["branched_from"] = branched_from
        atomic_write_text(self._inside(self.identity_file), json.dumps(record) + "\n")
        atomic_write_text(self._inside(self.config), json.dumps(config, indent=2) + "\n")
        self._identity = None

    def write_config(self, config: dict[str, Any]) -> None:
        atomic_write_text(self._inside(self.config), json.dumps(config, indent=2) + "\n")
        self._identity = None

    def read_config(self) -> dict[str, Any]:
        return self._read_json(self.config)

    def identity(self) -> dict[str, Any] | None:
        """What ties a checkpoint to this run (:data:`IDENTITY_KEYS`), or ``None`` for a run
        made before run identities (no ``identity.json``).

        Raises:
            RunDataError: ``config.json`` or ``identity.json`` is malformed.
        """
        if self._identity is None and self.identity_file.exists():
            config, record = self.read_config(), self._read_json(self.identity_file)
            if not isinstance(record.get("run_id"), str):
                raise RunDataError(f"{self.identity_file}: no run_id")
            self._identity = {
                **{k: config.get(k) for k in RUN_KEYS},
                "config_sha256": config_sha256(config),
                "run_id": record["run_id"],
            }
            self._saved_settings = _settings(config)
        return self._identity

    def torch_threads(self) -> int | None:
        """The torch intra-op thread count the run started with, or ``None`` where
        ``identity.json`` does not say (runs made before it did). Another count gives other
        floating-point sums, so a resume reproduces the uninterrupted run only with this one."""
        if not self.identity_file.exists():
            return None
        threads = self._read_json(self.identity_file).get("torch_threads")
        return threads if isinstance(threads, int) else None

    def branched_from(self) -> dict[str, Any] | None:
        """What this run was branched from (``identity.json``'s ``branched_from``, written by
        :meth:`branch`), or ``None`` for a run that started from scratch."""
        if not self.identity_file.exists():
            return None
        value = self._read_json(self.identity_file).get("branched_from")
        return value if isinstance(value, dict) else None

    def branch(
        self,
        source: RunDirectory,
        config: dict[str, Any],
        torch_threads: int | None = None,
        note: dict[str, Any] | None = None,
    ) -> dict[str, Any]:
        """Make this directory (absent or empty) a run of ``config`` that continues from
        ``source``'s newest checkpoint (see the module docstring, "Branching"). Only the
        caller knows that ``config`` computes the same records as ``source``'s up to that
        checkpoint (:mod:`c2bench.leaderboard.prefixes` checks it); this checks the files.
        ``torch_threads`` defaults to the source's (what its records were computed with);
        ``note`` adds entries to ``branched_from``. Returns ``branched_from``. Holds the
        source's lock while it reads it.

        Raises:
            FileExistsError: this directory exists and is not empty.
            RunDataError: ``source`` has no checkpoint, its newest one does not verify (a
                branch copies only a newest checkpoint that verifies), or its files do not.
            RunLockedError: another process holds ``source``.
        """
        if self.root.exists() and (not self.root.is_dir() or any(self.root.iterdir())):
            raise FileExistsError(f"{self.root} exists and is not empty: a branch is a new run")
        with source.lock():
            loaded = source.load_checkpoint()
            if loaded is None:
                raise RunDataError(f"{source.root}: no checkpoint to branch from")
            state, coverage, warning = loaded
            if warning:
                raise RunDataError(f"{source.root}: {warning}; a branch copies only the newest")
            source.verify_coverage(coverage)
            checkpoint_sha256 = Path(f"{source.checkpoint}.sha256").read_text()
            origin = source.identity() or {}
            record: dict[str, Any] = {
                "run_dir": os.path.relpath(source.root.resolve(), self.root.resolve()),
                "run_id": origin.get("run_id"),
                "method": origin.get("method"),
                "design_rows": coverage["design_rows"],
                "episode_rows": coverage["episode_rows"],
                "checkpoint_sha256": checkpoint_sha256.strip(),
                **(note or {}),
            }
            threads = source.torch_threads() if torch_threads is None else torch_threads
            staging = self.root.parent / f".{self.root.name}.branch.tmp"
            if staging.exists():  # a branch a kill cut short: never a run
                shutil.rmtree(staging)
            try:
                new = RunDirectory(staging)
                new.create(config, torch_threads=threads, branched_from=record)
                for path, keep in source._covered(coverage).items():
                    if path.exists():
                        data = source._inside(path).read_bytes()
                        lines = data.splitlines(keepends=True)[:keep]
                        atomic_write_bytes(staging / path.name, b"".join(lines))
                for name, digest in coverage["chunks"].items():
                    atomic_write_bytes(new.chunks / name, source._chunk_bytes(name, digest))
                for row in source._parse_designs(
                    source._covered_lines(source.designs, coverage["design_rows"])
                ):
                    policy = source.policy_path(row.iteration)
                    atomic_write_bytes(new.policy_path(row.iteration), policy.read_bytes())
                if source.best_policy.is_file():
                    atomic_write_bytes(
                        new.best_policy, source._inside(source.best_policy).read_bytes()
                    )
                new.save_checkpoint(state, coverage)  # the re-stamp: the new run's identity
                if self.root.exists():
                    self.root.rmdir()  # empty, checked above
                os.replace(staging, self.root)
            except BaseException:
                shutil.rmtree(staging, ignore_errors=True)
                raise
        self._identity = None
        return record

    def _stamp(self) -> dict[str, Any] | None:
        """The identity a checkpoint carries: the config's settings as saved (not their hash),
        so that a later version of the library, which may know more legacy keys, compares
        them as it reads them."""
        identity = self.identity()
        if identity is None:
            return None
        named = {k: identity[k] for k in (*_NAMED_KEYS, "run_id")}
        return {**named, "settings": self._saved_settings}

    def _check_identity(self, path: Path, stamp: dict[str, Any] | None) -> None:
        mine = self.identity()
        well_formed = isinstance(stamp, dict) and isinstance(stamp.get("settings"), dict)
        if stamp is not None and not well_formed:
            raise RunDataError(f"{path} carries a malformed run identity; nothing was changed")
        theirs = stamp
        if stamp is not None and mine is not None:
            theirs = {k: v for k, v in stamp.items() if k != "settings"}
            theirs["config_sha256"] = config_sha256(stamp["settings"])
        if theirs == mine:
            return
        if mine is None or theirs is None:
            what = "carries no run identity" if theirs is None else "has a run identity"
            where = "this run has one" if theirs is None else "this run has none"
            raise RunDataError(
                f"{path} {what} and {where} ({self.identity_file}): it belongs to another "
                "run; nothing was changed"
            )
        differing = [
            f"{k} {_short(theirs.get(k))} (this run: {_short(mine.get(k))})"
            for k in IDENTITY_KEYS
            if k != "config_sha256" and theirs.get(k) != mine.get(k)
        ]
        if theirs.get("config_sha256") != mine["config_sha256"]:
            a, b = _resolved(stamp["settings"]), _resolved(self._saved_settings)
            keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            differing.append(f"config differs in {keys}")
        raise RunDataError(
            f"{path} belongs to another run: {'; '.join(differing)}; nothing was changed"
        )

    # ------------------------------------------------------------------ summary
    def write_summary(self, summary: SummaryRecord) -> None:
        text = json.dumps(summary.to_row(), indent=2, default=float) + "\n"
        atomic_write_text(self._inside(self.summary), text)

    def read_summary(self) -> SummaryRecord | None:
        """The summary, checked, or ``None`` while the run is unfinished (no file yet).

        Raises:
            RunDataError: it is no JSON object, or not a summary record (naming the key).
        """
        if not self.summary.exists():
            return None
        return _record(SummaryRecord, self._read_json(self.summary), str(self.summary))

    def is_complete(self) -> bool:
        try:
            summary = self.read_summary()
        except RunDataError:
            return False
        return summary is not None and summary.complete

    def _read_json(self, path: Path) -> dict[str, Any]:
        try:
            value = json.loads(self._inside(path).read_text())
        except FileNotFoundError:
            raise RunDataError(f"{path}: missing") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise RunDataError(f"{path}: not valid JSON ({err})") from None
        if not isinstance(value, dict):
            raise RunDataError(f"{path}: expected a JSON object, got {type(value).__name__}")
        return value

    # ------------------------------------------------------------------ tables
    def _append_line(self, path: Path, line: str) -> list[str]:
        with naming(path), self._inside(path).open("a", newline="") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
        return [line]

    def _lines(self, path: Path) -> list[str]:
        """The file's lines (without their ends); ``[]`` when it does not exist."""
        if not self._inside(path).exists():
            return []
        try:
            return path.read_text().splitlines()
        except (OSError, UnicodeDecodeError) as err:
            raise RunDataError(f"{path}: unreadable ({err})") from None

    def append_design(self, record: DesignRecord) -> list[str]:
        """Append one design record; returns the line written (for :func:`chain_sha256`)."""
        return self._append_line(self.designs, json.dumps(record.to_row()))

    def read_designs(self) -> list[DesignRecord]:
        """Every design record, checked: one JSON object per line, each a
        :class:`~c2algos.codesign.records.DesignRecord`, with consecutive iterations from 0.

        Raises:
            RunDataError: naming the file, the line and what is wrong with it.
        """
        return self._parse_designs(self._lines(self.designs))

    def _parse_designs(self, lines: list[str]) -> list[DesignRecord]:
        records = []
        for n, row in enumerate(_json_lines(self.designs, lines), start=1):
            record = _record(DesignRecord, row, f"{self.designs}:{n}")
            if record.iteration != len(records):
                raise RunDataError(
                    f"{self.designs}:{n}: iteration {record.iteration!r}, expected {len(records)}"
                )
            records.append(record)
        return records

    def append_probe(self, record: ProbeRecord) -> list[str]:
        """Append one design iteration's probe record (see :func:`read_probe`); returns the
        line written."""
        return self._append_line(self.probe, json.dumps(record.to_row()))

    def read_probe(self) -> list[ProbeRecord]:
        """The surrogate probe's records, one per design iteration, in order
        (:class:`~c2algos.codesign.records.ProbeRecord`); ``[]`` for a run made without the
        probe.

        Raises:
            RunDataError: naming the file and line of a malformed record.
        """
        return self._parse_probe(self._lines(self.probe))

    def _parse_probe(self, lines: list[str]) -> list[ProbeRecord]:
        return [
            _record(ProbeRecord, row, f"{self.probe}:{n}")
            for n, row in enumerate(_json_lines(self.probe, lines), start=1)
        ]

    def append_episode(self, row: EpisodeRecord) -> list[str]:
        """Append one training-episode row (and the header, to a new table); returns the
        lines written."""
        new = not self._inside(self.episodes).exists()
        text = io.StringIO()
        writer = csv.writer(text, lineterminator="\n")
        if new:
            writer.writerow(EPISODE_COLUMNS)
        writer.writerow(["" if v is None else v for v in row.to_row().values()])
        with naming(self.episodes), self.episodes.open("a", newline="") as f:
            f.write(text.getvalue())
        return text.getvalue().splitlines()

    def read_episodes(self) -> list[EpisodeRecord]:
        """Every training-episode row, typed; ``RunDataError`` for a malformed row."""
        return self._parse_episodes(self._lines(self.episodes))

    def _parse_episodes(self, lines: list[str]) -> list[EpisodeRecord]:
        return [
            _record(EpisodeRecord, row, f"{self.episodes}:{n}")
            for n, row in enumerate(csv.DictReader(lines), start=2)
        ]

    def _covered_lines(self, path: Path, keep: int) -> list[str]:
        """The first ``keep`` lines of ``path``, which a checkpoint covers (read only)."""
        if keep and not self._inside(path).exists():
            raise RunDataError(f"{path}: missing, the checkpoint covers {keep} lines")
        lines = self._lines(path)
        if len(lines) < keep:
            raise RunDataError(f"{path}: {len(lines)} lines, the checkpoint covers {keep}")
        return lines[:keep]

    def _truncate_lines(self, path: Path, keep: int) -> None:
        """Cut ``path`` to its first ``keep`` lines, byte for byte (checked before)."""
        if keep == 0:
            self._inside(path).unlink(missing_ok=True)
            return
        data = self._inside(path).read_bytes()
        lines = data.splitlines(keepends=True)
        if len(lines) > keep:
            atomic_write_bytes(path, b"".join(lines[:keep]))

    # ------------------------------------------------------------------ policies
    def save_policy(self, iteration: int, save: Callable[[Path], Any], best: bool) -> str:
        """Write an iteration's policy with ``save(path)`` (SB3's ``model.save``) through a temp
        file and a rename, copy it to ``best_individual.zip`` when ``best``; returns its
        path relative to the run directory (what ``designs.jsonl`` records)."""
        policy = self.policy_path(iteration)
        policy.parent.mkdir(exist_ok=True)
        tmp = policy.with_name(f".{policy.name}.tmp")
        with naming(policy):
            save(tmp)
        tmp.replace(policy)
        if best:
            atomic_write_bytes(self._inside(self.best_policy), policy.read_bytes())
        return str(policy.relative_to(self.root))

    def restore_best_policy(self, iteration: int) -> None:
        """Recreate a deleted ``best_individual.zip`` from its iteration's policy."""
        if not self._inside(self.best_policy).exists():
            policy = self.policy_path(iteration)
            atomic_write_bytes(self.best_policy, policy.read_bytes())

    # ------------------------------------------------------------------ transitions
    def save_chunk(self, iteration: int, episode: int, chunk: dict[str, np.ndarray]) -> str:
        """Write one episode's transitions; returns the file's SHA-256."""
        buffer = io.BytesIO()
        np.savez(buffer, **chunk)
        data = buffer.getvalue()
        atomic_write_bytes(self.chunk_path(iteration, episode), data)
        return _sha256(data)

    def remove_stale_chunks(self, manifest: dict[str, str]) -> None:
        """Delete the chunks a checkpoint does not cover (written after it)."""
        for path in self._inside(self.chunks).glob("it*_ep*.npz"):
            if _CHUNK_NAME.fullmatch(path.name) and path.name not in manifest:
                self._inside(path).unlink()

    def _chunk_bytes(self, name: str, digest: str) -> bytes:
        path = self._inside(self.chunks / name)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise RunDataError(f"{path}: missing episode chunk; the run cannot resume") from None
        if _sha256(data) != digest:
            raise RunDataError(f"{path}: episode chunk fails its SHA-256; cannot resume")
        return data

    def load_chunks(self, manifest: dict[str, str]) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        """Yield ``(iteration, chunk)`` of every chunk in ``manifest`` (name -> SHA-256), in
        order, each verified against its hash."""
        for name in sorted(manifest):
            data = self._chunk_bytes(name, manifest[name])
            with np.load(io.BytesIO(data)) as npz:
                yield self.chunk_key(name)[0], {k: npz[k] for k in npz.files}

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self, state: dict[str, Any], coverage: dict[str, Any]) -> None:
        """Write ``state``, what it ``covers`` (table rows, chunk manifest) and the run's
        identity; keep the previous good checkpoint. The hash file is written before the
        checkpoint, so a kill between the two leaves a hash with no file (no checkpoint),
        never an unhashed file."""
        import torch as th  # here, so that reading tables (the leaderboard) needs no torch

        buffer = io.BytesIO()
        th.save({"state": state, "coverage": coverage, "identity": self._stamp()}, buffer)
        data = buffer.getvalue()
        for path in (self.checkpoint, self.previous_checkpoint):
            for suffix in ("", ".sha256"):
                self._inside(Path(f"{path}{suffix}"))
        if self._verified_bytes(self.checkpoint) is not None:
            # Two renames, not one: a kill between them is repaired by _finish_rotation.
            for suffix in ("", ".sha256"):
                os.replace(f"{self.checkpoint}{suffix}", f"{self.previous_checkpoint}{suffix}")
        atomic_write_text(Path(f"{self.checkpoint}.sha256"), _sha256(data) + "\n")
        atomic_write_bytes(self.checkpoint, data)

    def _cut_rotation(self) -> bool:
        """Whether a kill cut a rotation between its two renames: ``state.pt`` already moved
        to ``state.prev.pt``, its hash file still ``state.pt.sha256``."""
        digest = Path(f"{self.checkpoint}.sha256")
        if self.checkpoint.exists() or not digest.exists() or not self.previous_checkpoint.exists():
            return False
        return _sha256(self.previous_checkpoint.read_bytes()) == digest.read_text().strip()

    def _finish_rotation(self) -> None:
        """Complete a cut rotation (see :meth:`_cut_rotation`): the previous checkpoint is the
        newest, and its hash moves beside it."""
        if self._cut_rotation():
            os.replace(f"{self.checkpoint}.sha256", f"{self.previous_checkpoint}.sha256")

    def _verified_bytes(self, path: Path, digest_path: Path | None = None) -> bytes | None:
        try:
            data = self._inside(path).read_bytes()
            digest = self._inside(digest_path or Path(f"{path}.sha256")).read_text().strip()
        except OSError:
            return None
        return data if _sha256(data) == digest else None

    def load_checkpoint(self) -> tuple[dict[str, Any], dict[str, Any], str | None] | None:
        """``(state, coverage, warning)`` of the newest checkpoint that verifies, or ``None``
        when there is none yet. ``warning`` says when the previous one had to be used. Reads
        only: a rotation cut by a kill is completed by :meth:`restore`.

        Raises:
            RunDataError: checkpoints exist but none verifies and loads, or the one that does
                belongs to another run (its identity differs from :meth:`identity`).
        """
        import torch as th

        cut = self._cut_rotation()
        candidates = [p for p in (self.checkpoint, self.previous_checkpoint) if p.exists()]
        if not candidates:
            return None
        problems = []
        for path in candidates:
            digest = Path(f"{self.checkpoint}.sha256") if cut else None
            data = self._verified_bytes(path, digest)
            if data is None:
                problems.append(f"{path.name} fails its SHA-256 check")
                continue
            try:
                loaded = th.load(io.BytesIO(data), weights_only=True)
                state, coverage = loaded["state"], loaded["coverage"]
            except Exception as err:  # noqa: BLE001 - any unreadable checkpoint falls back
                problems.append(f"{path.name} does not load ({type(err).__name__})")
                continue
            self._check_identity(path, loaded.get("identity"))
            warning = f"{'; '.join(problems)}: resuming from {path.name}" if problems else None
            return state, coverage, warning
        raise RunDataError(f"{self.root}: no usable checkpoint ({'; '.join(problems)})")

    def verify_coverage(self, coverage: dict[str, Any]) -> None:
        """Check, reading only, everything :meth:`restore` and a resumed run rely on: the
        covered lines of the tables parse and have the SHA-256 the checkpoint recorded, every
        covered chunk is there with its SHA-256, and every covered design row's policy file
        exists (it cannot be recreated) with its recorded SHA-256.

        Raises:
            RunDataError: naming the first file that fails.
        """
        rows = coverage["design_rows"]
        designs = self._parse_designs(self._covered_lines(self.designs, rows))
        if self.probe.exists():
            self._parse_probe(self._covered_lines(self.probe, rows))
        episode_rows = coverage["episode_rows"]
        self._parse_episodes(
            self._covered_lines(self.episodes, episode_rows + 1 if episode_rows else 0)
        )
        for n, record in enumerate(designs, start=1):
            policy = self.policy_path(record.iteration)
            if not policy.is_file():
                raise RunDataError(
                    f"{policy}: missing (the policy of {self.designs.name} line {n}); it "
                    "cannot be recreated: restore it, or start the run again in another folder"
                )
        self._check_digests(coverage, designs)
        for name in sorted(coverage["chunks"]):
            self._chunk_bytes(name, coverage["chunks"][name])

    def repair_study(self) -> str | None:
        """Cut ``optuna.journal`` after its last whole line that parses (a write cut short,
        by a full disk or a kill, leaves half a line that Optuna cannot read, and its next
        append would glue a record onto it); returns what was dropped, or ``None``. The
        journal is derived data: the searches' studies, for optuna-dashboard, and the history
        study, rebuilt from ``designs.jsonl`` on every start; nothing a run computes reads it."""
        if not self._inside(self.study).is_file():
            return None
        data = self.study.read_bytes()
        keep = 0
        for line in data.splitlines(keepends=True):
            try:
                whole = line.endswith(b"\n") and isinstance(json.loads(line), dict)
            except ValueError:
                whole = False
            if not whole:
                break
            keep += len(line)
        if keep == len(data):
            return None
        dropped = data[keep:].count(b"\n") + (not data.endswith(b"\n"))
        atomic_write_bytes(self.study, data[:keep])
        return (
            f"{self.study}: dropped {len(data) - keep} bytes ({dropped} line(s)) from the first "
            "torn or malformed line on (a write cut short); the studies before it are kept"
        )

    def _covered(self, coverage: dict[str, Any]) -> dict[Path, int]:
        """How many lines of each table a checkpoint covers (``episodes.csv``: its header
        too; ``probe.jsonl``: a line per design row where the run has one)."""
        rows, episode_rows = coverage["design_rows"], coverage["episode_rows"]
        return {
            self.designs: rows,
            self.episodes: episode_rows + 1 if episode_rows else 0,
            self.probe: rows if self.probe.exists() else 0,
        }

    def table_digests(self, coverage: dict[str, Any]) -> dict[str, str]:
        """The :func:`chain_sha256` of the lines ``coverage`` covers, per table file name:
        what a checkpoint records (``coverage["sha256"]``), and checks on resume."""
        return {
            path.name: chain_sha256(self._covered_lines(path, keep))
            for path, keep in self._covered(coverage).items()
        }

    def new_coverage(self) -> dict[str, Any]:
        """What the first checkpoint of a run covers: no row, no chunk, no policy (and the
        hashes of no lines)."""
        coverage: dict[str, Any] = {"design_rows": 0, "episode_rows": 0, "chunks": {}}
        coverage["sha256"] = self.table_digests(coverage)
        coverage["policies"] = {}
        return coverage

    def complete_coverage(self, coverage: dict[str, Any]) -> None:
        """Give a checkpoint written before the hashes were recorded the hashes of what it
        covers (after :meth:`restore`), so the run records them from here on."""
        if "sha256" not in coverage:
            coverage["sha256"] = self.table_digests(coverage)
        if "policies" not in coverage:
            coverage["policies"] = self.policy_digests(self.read_designs())

    def cover_policy(self, coverage: dict[str, Any], policy: str) -> None:
        """Record the SHA-256 of a saved policy (``policy``: its path in the run directory, as
        :meth:`save_policy` returns it) in ``coverage``."""
        coverage["policies"][policy] = file_sha256(self._inside(self.root / policy))

    def policy_digests(self, records: list[DesignRecord]) -> dict[str, str]:
        """The SHA-256 of each record's policy file, by its path in the run directory."""
        digests = {}
        for record in records:
            policy = self.policy_path(record.iteration)
            digests[str(policy.relative_to(self.root))] = file_sha256(policy)
        return digests

    def _check_digests(self, coverage: dict[str, Any], designs: list[DesignRecord]) -> None:
        """The covered lines and policies against the SHA-256 the checkpoint recorded (a
        checkpoint written before they were recorded has none, and is not checked)."""
        recorded = coverage.get("sha256")
        if isinstance(recorded, dict):
            for path, keep in self._covered(coverage).items():
                digest = chain_sha256(self._covered_lines(path, keep))
                if recorded.get(path.name, "") != digest:
                    raise RunDataError(
                        f"{path}: its first {keep} lines, which the checkpoint covers, are not "
                        "the lines the run wrote (their SHA-256 differs): restore the file, or "
                        "start the run again in another folder; nothing was changed"
                    )
        policies = coverage.get("policies")
        if isinstance(policies, dict):
            for name, digest in self.policy_digests(designs).items():
                if name in policies and policies[name] != digest:
                    raise RunDataError(
                        f"{self.root / name}: not the policy the run saved (its SHA-256 "
                        "differs from the checkpoint's): restore it, or start the run again "
                        "in another folder; nothing was changed"
                    )

    def integrity(self, coverage: dict[str, Any]) -> dict[str, Any]:
        """What ``summary.json`` records of a finished run's files (``integrity``): each
        table's line count and :func:`chain_sha256`, each policy's SHA-256."""
        record: dict[str, Any] = {
            path.name: {"lines": keep, "sha256": coverage["sha256"][path.name]}
            for path, keep in self._covered(coverage).items()
        }
        record["policies"] = dict(coverage["policies"])
        return record

    def integrity_problems(self, integrity: Any) -> list[tuple[Path, str]]:
        """Every file that differs from what ``summary.json``'s ``integrity`` records: a
        table whose lines or line count differ, a policy missing or changed."""
        if not isinstance(integrity, dict) or not isinstance(integrity.get("policies"), dict):
            return [(self.summary, "its integrity record is malformed")]
        problems = []
        for path in (self.designs, self.episodes, self.probe):
            spec = integrity.get(path.name)
            if not isinstance(spec, dict) or not isinstance(spec.get("lines"), int):
                problems.append((self.summary, f"its integrity record of {path.name} is malformed"))
                continue
            lines = self._lines(path)
            if len(lines) != spec["lines"]:
                problems.append((path, f"{len(lines)} lines, summary.json records {spec['lines']}"))
            elif chain_sha256(lines) != spec.get("sha256"):
                problems.append(
                    (path, "its lines are not the ones the run wrote (their SHA-256 differs "
                     "from summary.json's)")
                )  # fmt: skip
        for name, digest in sorted(integrity["policies"].items()):
            path = self._inside(self.root / str(name))
            if not path.is_file():
                problems.append((path, "missing (summary.json records its SHA-256)"))
            elif file_sha256(path) != digest:
                problems.append(
                    (path, "not the policy the run saved (its SHA-256 differs from "
                     "summary.json's)")
                )  # fmt: skip
        return problems

    def recorded_policy_digests(self) -> dict[str, str]:
        """The SHA-256 of each policy as the run recorded it: ``summary.json``'s, else the
        newest checkpoint's (``{}`` for a run made before they were recorded, or without a
        checkpoint that loads)."""
        summary = self.read_summary()
        if summary is not None and summary.integrity is not None:
            policies = summary.integrity.get("policies")
            return dict(policies) if isinstance(policies, dict) else {}
        try:
            loaded = self.load_checkpoint()
        except RunDataError:
            return {}
        policies = loaded[1].get("policies") if loaded else None
        return dict(policies) if isinstance(policies, dict) else {}

    def restore(self, coverage: dict[str, Any]) -> None:
        """Bring the directory back to what a verified checkpoint covers: finish a cut
        rotation, delete stray temp files, truncate ``designs.jsonl``, ``probe.jsonl`` (a
        record per design row) and ``episodes.csv``, and delete uncovered chunks."""
        self._finish_rotation()
        self.remove_stray_temps()
        self._truncate_lines(self.designs, coverage["design_rows"])
        if self.probe.exists():
            self._truncate_lines(self.probe, coverage["design_rows"])
        episode_rows = coverage["episode_rows"]
        self._truncate_lines(self.episodes, episode_rows + 1 if episode_rows else 0)
        self.remove_stale_chunks(coverage["chunks"])

    def start_over(self) -> None:
        """Forget every result of a run that has no checkpoint yet (its config stays): delete
        the run's own files, never another file (see :meth:`foreign_entries`)."""
        self.remove_stray_temps()
        for path in (
            self.designs,
            self.probe,
            self.episodes,
            self.study,
            self.best_policy,
            self.summary,
        ):
            self._inside(path).unlink(missing_ok=True)
        self._remove_own_folders()

    def remove_run(self) -> None:
        """Delete every file a run wrote here but ``bench.log``, ``logs/`` and the held
        ``.lock`` (``c2 run --overwrite``); the user's files stay."""
        self.start_over()
        for path, ours in list(self._own_entries()):
            kept = path.name in (BENCH_LOG, ".lock") or _is_folder(path)
            if ours and path.parent == self.root and not kept:
                self._inside(path).unlink()
        self._identity = None

    def _remove_own_folders(self) -> None:
        """Delete the checkpoints, chunks and policies (their own files only), then the folders
        left empty."""
        for path, ours in list(self._own_entries()):
            if ours and path.parent not in (self.root, self.logs) and not _is_folder(path):
                self._inside(path).unlink()
        for folder in (self.chunks, self.root / "checkpoints", self.policies):
            if folder.is_dir() and not folder.is_symlink() and not any(folder.iterdir()):
                self._inside(folder).rmdir()


def _json_lines(path: Path, lines: list[str]) -> Iterator[Any]:
    """Each line of a JSON-lines table, parsed; ``RunDataError`` naming a malformed one."""
    for n, line in enumerate(lines, start=1):
        try:
            yield json.loads(line)
        except json.JSONDecodeError as err:
            raise RunDataError(f"{path}:{n}: malformed line ({err})") from None


def _record(kind: type[Any], row: Any, where: str) -> Any:
    """``kind.from_row(row)``, its :class:`RecordError` raised as :class:`RunDataError`."""
    try:
        return kind.from_row(row, where)
    except RecordError as err:
        raise RunDataError(str(err)) from None


def _is_folder(path: Path) -> bool:
    return path.is_dir() and not path.is_symlink()


def _short(value: Any) -> str:
    """An identity value for a message: hashes and ids cut to 12 characters."""
    return repr(value[:12] + "...") if isinstance(value, str) and len(value) > 16 else repr(value)


def finite(value: Any) -> bool:
    """Whether ``value`` is a finite real number (for checks of table values)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def tree_snapshot(root: Path | str) -> dict[str, str]:
    """Every entry under ``root``: a file's SHA-256, a link's target, ``dir`` for a folder.

    What a refused operation must leave unchanged: compare the snapshots before and after
    (a refused resume leaves its run directory, and everything outside it, as it was).
    """
    root = Path(root)
    entries = {}
    for path in sorted(root.rglob("*")):
        key = str(path.relative_to(root))
        if path.is_symlink():
            entries[key] = f"-> {os.readlink(path)}"
        elif path.is_dir():
            entries[key] = "dir"
        else:
            entries[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return entries
