"""``c2 export-dataset``: a run's transitions (its D_pop) as a Minari dataset.

One Minari episode per training episode of the run, every design's included: observations end
with the design, as in the env; actions are in the env's units (the loop stores SB3's scaled
[-1, 1] actions); each episode's ``infos`` carry its ``iteration``, ``episode`` and ``morph``
(the design, in ``morph_names`` order) and the dataset's description names the run (and, for a
mixed design space, each categorical variable's catalogue: its value is a choice index), so
per-design subsets are a filter away. The observations' design entries are the recorded
design itself, as the env observed it (the replay buffer keeps float32, which would put a
stepped 0.6 off its grid at 0.60000002); the other entries are the buffer's. The dataset's
env spec holds the run's best design as the env argument ``morph``:
``dataset.recover_environment()`` (and ``eval_env=True``) builds that design,
``dataset.recover_environment(morph=episode.infos["morph"][0])`` an episode's.
Minari is an optional dependency: ``pip install "c2-codesign[minari]"``.
"""

from __future__ import annotations

import dataclasses
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from c2algos.codesign import make_env
from c2bench.evaluate import read_run_config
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
        out: the datasets root (``MINARI_DATASETS_PATH`` when loading it back), absolute or
            relative to the working folder.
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
    settings = read_run_config(rundir)
    config = settings.config
    env_name = config.env_id.rsplit(":", 1)[-1].removesuffix("-v0")
    dataset_id = dataset_id or f"c2/{env_name}-{config.method}-seed{config.seed}-v0"
    designs, best = _designs(rundir)
    # The env (and so the dataset's env spec, which recover_environment makes) has the best
    # design as its constructor argument: a design the dataset holds, not the stock one.
    env = make_env(dataclasses.replace(config, env_kwargs={**config.env_kwargs, "morph": best}))
    low, high = env.action_space.low, env.action_space.high
    width = len(env.unwrapped.morph_names)  # the design: the observation's last entries
    episodes = []
    for k, (name, chunk) in enumerate(_named_chunks(rundir)):
        if len(chunk.get("observations", ())) == 0:
            continue
        n = len(chunk["observations"])
        observations = np.concatenate([chunk["observations"], chunk["next_observations"][-1:]])
        observations = observations.astype(np.float64)
        terminal = chunk["dones"].astype(bool) & ~chunk["timeouts"].astype(bool)
        iteration, episode = rundir.chunk_key(name)
        if iteration not in designs:
            raise RunDataError(
                f"{rundir.root}: the checkpoint covers episodes of design iteration {iteration}, "
                f"which {rundir.designs.name} does not record"
            )
        design = np.asarray(designs[iteration], np.float64)
        observations[:, -width:] = design
        episodes.append(
            EpisodeBuffer(
                id=k,
                observations=observations,
                actions=(low + (chunk["actions"] + 1.0) * 0.5 * (high - low)).astype(np.float32),
                rewards=chunk["rewards"].astype(np.float64),
                terminations=terminal,
                truncations=chunk["timeouts"].astype(bool),
                infos={
                    "iteration": np.full(n + 1, iteration),
                    "episode": np.full(n + 1, episode),
                    "morph": np.tile(design, (n + 1, 1)),
                },
            )
        )
    # Absolute: Minari joins a relative root onto paths it has already made from it.
    with _datasets_root(Path(out).absolute()):
        dataset = minari.create_dataset_from_buffers(
            dataset_id=dataset_id,
            buffer=episodes,
            env=env,
            eval_env=env,  # the best design, also for recover_environment(eval_env=True)
            algorithm_name=f"c2 co-design loop, method {config.method}",
            description=(
                f"D_pop of the co-design run {config.env_id} / {config.method} / seed "
                f"{config.seed} (profile {settings.profile}): every training episode of every "
                "design; the design is the observation's last entries (and infos['morph']), "
                "infos['iteration'] names the design iteration, and the env spec holds the "
                "best design (recover_environment(morph=...) makes another)."
                + _catalogue_text(env.unwrapped)
            ),
        )
    env.close()
    return dataset


def _catalogue_text(unwrapped: Any) -> str:
    """The description's sentence on the categorical design variables (empty without)."""
    variables = getattr(unwrapped.morph_space, "variables", ())
    named = [f"{v.name}: {v.allowed_text()}" for v in variables if v.kind == "categorical"]
    if not named:
        return ""
    return " Categorical design variables hold a choice index: " + "; ".join(named) + "."


def _designs(rundir: RunDirectory) -> tuple[dict[int, list[float]], Any]:
    """The design of every iteration a checkpoint covers (finished ones from
    ``designs.jsonl``, the current one from the checkpoint) and the best finished design
    (before the first finishes: the current one)."""
    records = rundir.read_designs()
    designs = {r.iteration: [float(v) for v in r.morph.values()] for r in records}
    loaded = rundir.load_checkpoint()
    current = loaded[0]["progress"] if loaded is not None else {}
    if current.get("design") is not None:
        designs[current["iteration"]] = [float(v) for v in current["design"]["morph"]]
    if records:
        return designs, dict(max(records, key=lambda r: r.eval_return).morph)
    if current.get("design") is not None:
        return designs, designs[current["iteration"]]
    raise RunDataError(f"{rundir.root}: no design iteration started, so no transitions to export")


def _named_chunks(rundir: RunDirectory):
    manifest = _chunk_manifest(rundir)
    names = sorted(manifest)
    for name, (_, chunk) in zip(names, rundir.load_chunks(manifest), strict=True):
        yield name, chunk
