"""``c2 export-dataset``: a run's transitions (its D_pop) as a Minari dataset.

One Minari episode per training episode of the run, every design's included: observations end
with the design, as in the env; actions are in the env's units (the loop stores SB3's scaled
[-1, 1] actions); each episode's ``infos`` carry its ``iteration`` and ``episode`` and the
dataset's description names the run, so per-design subsets are a filter away. Minari is an
optional dependency: ``pip install "c2-codesign[minari]"``.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from c2algos.codesign import RunConfig, make_env
from c2bench.rundir import RunDataError, RunDirectory


@contextmanager
def _datasets_root(root: Path):
    """Minari finds datasets under ``MINARI_DATASETS_PATH``; point it at ``root``."""
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH")
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous


def _chunk_manifest(rundir: RunDirectory) -> dict[str, str]:
    loaded = rundir.load_checkpoint()
    if loaded is None:
        raise RunDataError(f"{rundir.root}: no checkpoint, so no transitions to export")
    return loaded[1]["chunks"]


def export_dataset(run_dir: Path | str, out: Path | str, dataset_id: str | None = None) -> Any:
    """Write the run's transitions as the Minari dataset ``dataset_id`` under ``out``.

    Args:
        run_dir: a run directory of ``c2 run`` (finished or not: what its checkpoint covers).
        out: the datasets root (``MINARI_DATASETS_PATH`` when loading it back).
        dataset_id: default ``c2/<env>-<method>-seed<S>-v0`` (Minari's id syntax).

    Returns:
        The :class:`minari.MinariDataset`.
    """
    try:
        import minari
        from minari.data_collector import EpisodeBuffer
    except ImportError as err:
        raise RuntimeError(
            'export-dataset needs Minari: pip install "c2-codesign[minari]"'
        ) from err
    rundir = RunDirectory(run_dir)
    config = RunConfig.from_dict(rundir.read_config())
    env_name = config.env_id.rsplit(":", 1)[-1].removesuffix("-v0")
    dataset_id = dataset_id or f"c2/{env_name}-{config.method}-seed{config.seed}-v0"
    env = make_env(config)
    low, high = env.action_space.low, env.action_space.high
    episodes = []
    for k, (name, chunk) in enumerate(_named_chunks(rundir)):
        if len(chunk.get("observations", ())) == 0:
            continue
        n = len(chunk["observations"])
        observations = np.concatenate([chunk["observations"], chunk["next_observations"][-1:]])
        terminal = chunk["dones"].astype(bool) & ~chunk["timeouts"].astype(bool)
        iteration, episode = rundir.chunk_key(name)
        episodes.append(
            EpisodeBuffer(
                id=k,
                observations=observations.astype(np.float64),
                actions=(low + (chunk["actions"] + 1.0) * 0.5 * (high - low)).astype(np.float32),
                rewards=chunk["rewards"].astype(np.float64),
                terminations=terminal,
                truncations=chunk["timeouts"].astype(bool),
                infos={
                    "iteration": np.full(n + 1, iteration),
                    "episode": np.full(n + 1, episode),
                },
            )
        )
    with _datasets_root(Path(out)):
        dataset = minari.create_dataset_from_buffers(
            dataset_id=dataset_id,
            buffer=episodes,
            env=env,
            algorithm_name=f"c2 co-design loop, method {config.method}",
            description=(
                f"D_pop of the co-design run {config.env_id} / {config.method} / seed "
                f"{config.seed} (profile {config.profile}): every training episode of every "
                "design; the design is the observation's last entries and infos['iteration'] "
                "names the design iteration."
            ),
        )
    env.close()
    return dataset


def _named_chunks(rundir: RunDirectory):
    manifest = _chunk_manifest(rundir)
    names = sorted(manifest)
    for name, (_, chunk) in zip(names, rundir.load_chunks(manifest), strict=True):
        yield name, chunk
