"""The outer co-design loop (Algorithm 1): choose a design, train on it, evaluate, repeat.

Design iteration ``i``:

1. choose the design: the i-th initial design, or (per the method) the argmax of the
   Q-surrogate found by a fresh Optuna study / PSO, or a uniformly random design;
2. start it: empty D_ind, initialise the individual from the population;
3. train: per episode collect, store, update beta, update both networks; checkpoint;
4. evaluate the individual deterministically and append a line to ``designs.jsonl``.

Every random draw comes from a seed derived from ``(seed, iteration, episode)`` or from a
generator stored in the checkpoint, so a resumed run repeats the uninterrupted one exactly
(same machine, same thread count).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from tqdm.auto import tqdm

from c2algos.codesign.config import RunConfig
from c2algos.codesign.methods import get_method
from c2algos.codesign.rundir import RunDirectory, atomic_write_text
from c2algos.codesign.search import optuna_search, pso_search
from c2algos.codesign.trainer import ConcurrentTrainer

_EVAL_SEED_OFFSET = 1_000_000  # eval episodes never reuse a training episode's seed


def derive_seed(*keys: int) -> int:
    """A 32-bit seed that depends on every key (NumPy's SeedSequence hashing)."""
    return int(np.random.SeedSequence([int(k) for k in keys]).generate_state(1)[0])


def resolve_device(device: str) -> str:
    if device == "auto":
        return "cuda" if th.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not th.cuda.is_available():
        raise ValueError(f"device = {device!r} was requested but CUDA is not available")
    return device


def make_env(config: RunConfig) -> gym.Env:
    """The run's env, with the profile's episode length; a clear error for unknown ids."""
    if config.env_id not in gym.registry:
        known = sorted(k for k in gym.registry if "C2" in k) or sorted(gym.registry)[:10]
        raise ValueError(f"unknown env {config.env_id!r}; registered co-design envs: {known}")
    env = gym.make(config.env_id, max_episode_steps=config.episode_length)
    for attr in ("morph_names", "morph_space", "set_morph", "validate_morph"):
        if not hasattr(env.unwrapped, attr):
            raise ValueError(
                f"env {config.env_id!r} does not follow the design-space contract: no {attr!r}"
            )
    return env


@dataclass
class Progress:
    """Where the run stands; saved in every checkpoint."""

    iteration: int = 0
    episode: int = 0
    design: dict[str, Any] | None = None  # morph, source, surrogate of the current iteration
    best: dict[str, Any] | None = None
    design_rows: int = 0
    episode_rows: int = 0
    env_steps: int = 0
    iteration_wall_s: float = 0.0
    search_s: float = 0.0
    checkpoint_s: float = 0.0


class CoDesignRun:
    """One resumable co-design run writing into ``out_dir`` (see :mod:`c2algos.codesign.rundir`).

    Raises ``ValueError`` for an invalid config or initial design, and ``FileExistsError``
    when ``out_dir`` already holds a run and ``resume`` is false, before any training.
    """

    def __init__(
        self, config: RunConfig, out_dir: Path | str, resume: bool = False, progress: bool = True
    ) -> None:
        config.validate()
        self.config = config
        self.method = get_method(config.method)
        self.sampler = self.method.sampler or config.search_sampler
        self.device = resolve_device(config.device)
        self.env = make_env(config)
        self.space = self.env.unwrapped.morph_space
        self.names = tuple(self.env.unwrapped.morph_names)
        self.initial_designs = self._initial_designs()
        self.dir = RunDirectory(out_dir)
        self.show_progress = progress
        checkpoint = self._claim_directory(resume)

        np.random.seed(config.seed)
        th.manual_seed(config.seed)
        self.trainer = ConcurrentTrainer(
            self.env, self.method, config, self.device, log_dir=self.dir.log_dir()
        )
        self.progress = Progress()
        if checkpoint is not None:
            self._restore(checkpoint)

    # ------------------------------------------------------------------ setup
    def _initial_designs(self) -> list[np.ndarray]:
        """The official list where the profile has one for this env, else default + random."""
        cfg = self.config
        listed = cfg.initial_designs.get(cfg.env_id, [])
        designs = []
        for i, morph in enumerate(listed[: cfg.n_initial_designs]):
            try:
                designs.append(self.env.unwrapped.validate_morph(morph))
            except ValueError as err:
                raise ValueError(f"initial design #{i} for {cfg.env_id}: {err}") from None
        if not listed and cfg.n_initial_designs:
            designs.append(self.env.unwrapped.default_morph.copy())
        rng = np.random.default_rng(derive_seed(cfg.seed, 0, 7))
        while len(designs) < cfg.n_initial_designs:
            designs.append(rng.uniform(self.space.low, self.space.high))
        return designs

    def _claim_directory(self, resume: bool) -> dict[str, Any] | None:
        """Write config.json, or check it matches; return the checkpoint to resume from."""
        mine = self.config.to_dict()
        if self.dir.config.exists():
            theirs = json.loads(self.dir.config.read_text())
            if not resume:
                raise FileExistsError(
                    f"{self.dir.root} already holds a run; pass --resume to continue it "
                    "or choose another --out"
                )
            differing = sorted(
                k for k in set(mine) | set(theirs) if k != "device" and mine.get(k) != theirs.get(k)
            )
            if differing:
                raise ValueError(
                    f"{self.dir.root} holds another run's config (differs in {differing}); "
                    "it is not overwritten: choose another --out"
                )
            return self.dir.load_checkpoint()
        self.dir.root.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.dir.config, json.dumps(mine, indent=2))
        return None

    def _restore(self, checkpoint: dict[str, Any]) -> None:
        self.progress = Progress(**checkpoint["progress"])
        self.trainer.load_state_dict(checkpoint["trainer"])
        p = self.progress
        for it, chunk in self.dir.load_chunks(p.iteration, p.episode):
            self.trainer.add_chunk(
                chunk, current_design=(it == p.iteration and p.design is not None)
            )
        if p.design is not None:
            self.env.unwrapped.set_morph(p.design["morph"])
        self.dir.truncate_tables(p.design_rows, p.episode_rows)
        np.random.set_state(checkpoint["rng"]["numpy"])
        th.set_rng_state(checkpoint["rng"]["torch"])

    def _checkpoint(self) -> None:
        start = time.perf_counter()
        self.dir.save_checkpoint(
            {
                "progress": vars(self.progress),
                "trainer": self.trainer.state_dict(),
                "rng": {"numpy": np.random.get_state(), "torch": th.get_rng_state()},
            }
        )
        self.progress.checkpoint_s += time.perf_counter() - start

    # ------------------------------------------------------------------ design choice
    def episodes_for(self, iteration: int) -> int:
        cfg = self.config
        return (
            cfg.initial_episodes if iteration < cfg.n_initial_designs else cfg.episodes_per_design
        )

    def _uniform(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.space.low, self.space.high)

    def choose_design(self, iteration: int) -> dict[str, Any]:
        """The design of ``iteration``, its source and the surrogate's prediction for it."""
        cfg = self.config
        rng = np.random.default_rng(derive_seed(cfg.seed, iteration, 1))
        start = time.perf_counter()
        surrogate = None
        if len(self.trainer.d_init):
            surrogate = self.trainer.surrogate(cfg.surrogate_states, rng)
        search_seed = derive_seed(cfg.seed, iteration, 2)
        if iteration < cfg.n_initial_designs:
            morph, source = self.initial_designs[iteration], "initial"
        elif self.method.search == "random" or surrogate is None:
            morph, source = self._uniform(rng), "random"
        elif self.method.search == "pso":
            result = pso_search(
                surrogate,
                self.space.low,
                self.space.high,
                seed=search_seed,
                n_particles=cfg.pso_particles,
                iterations=cfg.pso_iterations,
                c1=cfg.pso_c1,
                c2=cfg.pso_c2,
                w=cfg.pso_w,
            )
            morph, source = result.best_design, "optimized"
        else:
            result = optuna_search(
                surrogate,
                self.names,
                self.space.low,
                self.space.high,
                sampler=self.sampler,
                seed=search_seed,
                n_random=cfg.search_random_steps,
                n_guided=cfg.search_bo_steps,
                storage=self.dir.storage_url,
                study_name=f"iteration-{iteration:03d}",
                kappa=cfg.ucb_kappa,
            )
            morph, source = result.best_design, "optimized"
        morph = self.env.unwrapped.validate_morph(np.clip(morph, self.space.low, self.space.high))
        predicted = None if surrogate is None else float(surrogate(morph[None])[0])
        self.progress.search_s = time.perf_counter() - start
        return {"morph": morph.tolist(), "source": source, "surrogate": predicted}

    # ------------------------------------------------------------------ the loop
    def run(self) -> dict[str, Any]:
        """Run (or continue) to the last design iteration; returns the summary."""
        cfg, p = self.config, self.progress
        total = sum(self.episodes_for(i) for i in range(cfg.design_iterations))
        done = sum(self.episodes_for(i) for i in range(p.iteration)) + p.episode
        with tqdm(total=total, initial=done, disable=not self.show_progress, unit="ep") as bar:
            while p.iteration < cfg.design_iterations:
                self._run_iteration(bar)
        return self._finish()

    def _run_iteration(self, bar: tqdm) -> None:
        cfg, p, trainer = self.config, self.progress, self.trainer
        mark = time.perf_counter()
        if p.design is None:
            trainer.timing.clear()
            p.iteration_wall_s = p.checkpoint_s = 0.0
            p.design = self.choose_design(p.iteration)
            trainer.start_design(np.asarray(p.design["morph"]))
        bar.set_description(f"design {p.iteration + 1}/{cfg.design_iterations}")
        while p.episode < self.episodes_for(p.iteration):
            warmup = (
                self.method.pop_warmup
                and p.episode < cfg.pop_warmup_episodes
                and trainer.population is not None
            )
            chunk = trainer.train_episode(
                derive_seed(cfg.seed, p.iteration, p.episode),
                collector="population" if warmup else "individual",
                update=not warmup,
            )
            self.dir.save_chunk(p.iteration, p.episode, chunk)
            self.dir.append_episode(
                {
                    "iteration": p.iteration,
                    "episode": p.episode,
                    "return": float(chunk["episode_return"]),
                    "length": int(chunk["episode_length"]),
                    "beta": trainer.beta,
                }
            )
            p.episode += 1
            p.episode_rows += 1
            p.env_steps += int(chunk["episode_length"])
            now = time.perf_counter()
            p.iteration_wall_s += now - mark
            mark = now
            self._checkpoint()
            bar.update(1)
        start = time.perf_counter()
        seeds = [
            derive_seed(cfg.seed, p.iteration, _EVAL_SEED_OFFSET + k)
            for k in range(cfg.eval_episodes)
        ]
        returns = trainer.evaluate(seeds)
        eval_s = time.perf_counter() - start
        record = {
            "iteration": p.iteration,
            "morph": dict(zip(self.names, p.design["morph"], strict=True)),
            "source": p.design["source"],
            "surrogate": p.design["surrogate"],
            "eval_return": float(np.mean(returns)),
            "eval_returns": returns,
            "wall_time_s": p.iteration_wall_s + time.perf_counter() - mark,
            "episodes": self.episodes_for(p.iteration),
            "env_steps": p.env_steps,
            "timing_s": {
                "env_steps": trainer.timing["env_s"],
                "individual_updates": trainer.timing["ind_update_s"],
                "population_updates": trainer.timing["pop_update_s"],
                "surrogate_and_search": p.search_s,
                "checkpointing": p.checkpoint_s,
                "evaluation": eval_s,
            },
        }
        self.dir.append_design(record)
        p.design_rows += 1
        if p.best is None or record["eval_return"] > p.best["eval_return"]:
            p.best = {k: record[k] for k in ("iteration", "morph", "eval_return")}
            tmp = self.dir.best_policy.with_name(".best_individual.tmp.zip")
            trainer.individual.save(tmp)
            tmp.replace(self.dir.best_policy)
        p.iteration += 1
        p.episode = 0
        p.design = None
        self._checkpoint()
        bar.write(
            f"design {record['iteration']} ({record['source']}): eval return "
            f"{record['eval_return']:.1f}, surrogate {record['surrogate']}"
        )

    def _finish(self) -> dict[str, Any]:
        from c2algos.codesign.plots import plot_designs

        best = self.progress.best
        self.env.unwrapped.set_morph(best["morph"])
        suffix = getattr(self.env.unwrapped, "design_file_suffix", ".xml")
        exported = self.env.unwrapped.export_design(self.dir.root / f"best_design{suffix}")
        exported.pop("path", None)  # absolute; the file is best_design_file in the run dir
        plot_designs(
            self.dir.read_designs(),
            self.dir.plot,
            title=f"{self.config.method} on {self.config.env_id}",
        )
        summary = {
            "status": "complete",
            "env_id": self.config.env_id,
            "method": self.config.method,
            "seed": self.config.seed,
            "profile": self.config.profile,
            "best": best,
            "best_design_file": f"best_design{suffix}",
            "best_design_export": exported,
            "individual_class": type(self.trainer.individual).__name__,
            "best_policy": self.dir.best_policy.name,
            "env_steps": self.progress.env_steps,
        }
        atomic_write_text(self.dir.summary, json.dumps(summary, indent=2, default=float))
        self.env.close()
        return summary


def run_codesign(
    config: RunConfig, out_dir: Path | str, resume: bool = False, progress: bool = True
) -> dict[str, Any]:
    """Run a co-design experiment to completion; see :class:`CoDesignRun`."""
    return CoDesignRun(config, out_dir, resume=resume, progress=progress).run()
