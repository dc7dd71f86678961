"""The run directory: every artefact of a co-design run, written so a kill -9 loses nothing.

=========================  ==============================================================
``config.json``            the full resolved :class:`RunConfig`
``designs.jsonl``          one JSON object per finished design iteration
``episodes.csv``           iteration, episode, return, length, beta of every training episode
``study.db``               the Optuna studies (sqlite; ``optuna-dashboard sqlite:///study.db``)
``logs/session-K/``        SB3 logger output (CSV, TensorBoard when installed) per launch
``checkpoints/state.pt``   networks, optimisers, beta, RNG states, progress (atomic)
``checkpoints/episodes/``  one ``.npz`` of transitions per training episode (append-only)
``best_individual.zip``    the SB3 individual policy of the best design so far
``best_design.*``          the best design exported by the env (MJCF or URDF)
``eval_return.png``        evaluation return and surrogate per design iteration
``summary.json``           written last: ``status: complete`` and the best design
=========================  ==============================================================

Transitions are stored once per episode as an append-only chunk rather than as buffer
snapshots: D_pop (up to 1e7 transitions) is rebuilt on resume by replaying the chunks, so a
checkpoint costs the size of one episode plus the networks.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

EPISODE_COLUMNS = ("iteration", "episode", "return", "length", "beta")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temp file + rename: readers never see half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


class RunDirectory:
    """Paths and I/O of one run directory."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)
        self.config = self.root / "config.json"
        self.designs = self.root / "designs.jsonl"
        self.episodes = self.root / "episodes.csv"
        self.study = self.root / "study.db"
        self.checkpoint = self.root / "checkpoints" / "state.pt"
        self.chunks = self.root / "checkpoints" / "episodes"
        self.best_policy = self.root / "best_individual.zip"
        self.plot = self.root / "eval_return.png"
        self.summary = self.root / "summary.json"

    @property
    def storage_url(self) -> str:
        return f"sqlite:///{self.study.resolve()}"

    def log_dir(self) -> Path:
        """A fresh ``logs/session-K`` per launch (SB3's CSV writer truncates existing files)."""
        k = 0
        while (self.root / "logs" / f"session-{k}").exists():
            k += 1
        return self.root / "logs" / f"session-{k}"

    # ------------------------------------------------------------------ tables
    def append_design(self, record: dict[str, Any]) -> None:
        with self.designs.open("a") as f:
            f.write(json.dumps(record) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def read_designs(self) -> list[dict[str, Any]]:
        if not self.designs.exists():
            return []
        return [json.loads(line) for line in self.designs.read_text().splitlines() if line.strip()]

    def append_episode(self, row: dict[str, Any]) -> None:
        new = not self.episodes.exists()
        with self.episodes.open("a") as f:
            if new:
                f.write(",".join(EPISODE_COLUMNS) + "\n")
            f.write(",".join("" if row[c] is None else str(row[c]) for c in EPISODE_COLUMNS) + "\n")

    def truncate_tables(self, n_designs: int, n_episodes: int) -> None:
        """Drop rows written after the checkpoint (they will be produced again)."""
        for path, keep in ((self.designs, n_designs), (self.episodes, n_episodes + 1)):
            if path.exists():
                lines = path.read_text().splitlines(keepends=True)
                if len(lines) > keep:
                    atomic_write_text(path, "".join(lines[:keep]))

    # ------------------------------------------------------------------ transitions
    def chunk_path(self, iteration: int, episode: int) -> Path:
        return self.chunks / f"it{iteration:04d}_ep{episode:05d}.npz"

    def save_chunk(self, iteration: int, episode: int, chunk: dict[str, np.ndarray]) -> None:
        buffer = io.BytesIO()
        np.savez(buffer, **chunk)
        atomic_write_bytes(self.chunk_path(iteration, episode), buffer.getvalue())

    def load_chunks(self, iteration: int, episode: int):
        """Yield ``(iteration, chunk)`` of every chunk saved before ``(iteration, episode)``."""
        for path in sorted(self.chunks.glob("it*_ep*.npz")):
            it, ep = int(path.stem[2:6]), int(path.stem[9:])
            if (it, ep) < (iteration, episode):
                with np.load(path) as data:
                    yield it, {k: data[k] for k in data.files}
            else:  # written after the checkpoint: it will be collected again
                path.unlink()

    # ------------------------------------------------------------------ checkpoint
    def save_checkpoint(self, state: dict[str, Any]) -> None:
        buffer = io.BytesIO()
        th.save(state, buffer)
        atomic_write_bytes(self.checkpoint, buffer.getvalue())

    def load_checkpoint(self) -> dict[str, Any] | None:
        if not self.checkpoint.exists():
            return None
        return th.load(self.checkpoint, weights_only=False)
