"""The outer co-design loop (Algorithm 1) as a library: choose a design, train, evaluate, repeat.

Design iteration ``i``:

1. choose the design: the i-th initial design; then the method's search of
   :data:`~c2algos.codesign.search.SEARCHES` proposes one (the argmax of the Q-surrogate found
   by a fresh Optuna study or PSO, the next design of a fixed sequence, or a uniformly random
   design; ``alternate_random_designs``: a random one every other later iteration);
2. start it: empty D_ind, initialise the individual from the population;
3. train: per episode collect (the first ``pop_warmup_episodes`` with the population policy),
   store, update beta, update both networks;
4. evaluate the individual (and, with ``eval_population``, the population) deterministically;
5. with ``probe_designs``, score held-out probe designs with the surrogate and try them
   zero-shot (:mod:`c2algos.codesign.probe`), reported before the design record.

:class:`CoDesign` reads and writes no files: it reports every finished episode and design
iteration to a :class:`CoDesignCallback` and exposes its whole state as a ``state_dict`` of
tensors and plain values, from which an application (the ``c2`` command, :mod:`c2bench.run`)
makes resumable run directories. Every random draw comes from a seed derived from
``(seed, iteration, episode)`` or from a generator held in that state, so a resumed run repeats
the uninterrupted one exactly (same machine, same thread count).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
import torch as th

from c2algos.codesign.config import RunConfig
from c2algos.codesign.guard import TrustRegion, get_guard, guarded_search
from c2algos.codesign.initial_designs import DEFAULT_RULE, drawn_initial_designs
from c2algos.codesign.methods import MethodSpec, get_method
from c2algos.codesign.probe import SurrogateProbe, probe_designs
from c2algos.codesign.records import (
    RUN_KEYS,
    SOURCE_INITIAL,
    DesignRecord,
    EpisodeRecord,
    ProbeRecord,
)
from c2algos.codesign.search import SEARCHES, SearchRequest, SearchSpec
from c2algos.codesign.trainer import Chunk, ConcurrentTrainer

CONTRACT = ("morph_names", "morph_space", "default_morph", "set_morph", "validate_morph")
_EVAL_SEED_OFFSET = 1_000_000  # eval episodes never reuse a training episode's seed
_INITIAL_SEED_OFFSET = 2_000_000  # the drawn initial designs: no episode's or eval's seed


def derive_seed(*keys: int) -> int:
    """A 32-bit seed that depends on every key (NumPy's SeedSequence hashing)."""
    return int(np.random.SeedSequence([int(k) for k in keys]).generate_state(1)[0])


def eval_seeds(config: RunConfig, iteration: int) -> list[int]:
    """The seeds of the evaluation episodes of ``iteration`` (recorded with each design)."""
    return [
        derive_seed(config.seed, iteration, _EVAL_SEED_OFFSET + k)
        for k in range(config.eval_episodes)
    ]


def resolve_device(device: str) -> str:
    if device == "auto":
        return "cuda" if th.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not th.cuda.is_available():
        raise ValueError(f"device = {device!r} was requested but CUDA is not available")
    return device


def make_env(config: RunConfig) -> gym.Env:
    """The run's env with its ``env_kwargs`` and episode length; clear errors for bad ids."""
    try:
        env = gym.make(config.env_id, max_episode_steps=config.episode_length, **config.env_kwargs)
    except gym.error.Error as err:
        c2 = sorted(k for k in gym.registry if k.split(":")[-1].startswith("C2"))
        hint = f"registered co-design envs: {c2}" if c2 else "import the package that registers it"
        raise ValueError(
            f"env {config.env_id!r} cannot be made ({err}); {hint}, or use the "
            "'module:EnvId' form (e.g. c2envs:C2Ant-v0)"
        ) from None
    except TypeError as err:
        raise ValueError(f"env_kwargs = {config.env_kwargs!r} for {config.env_id}: {err}") from None
    missing = [a for a in CONTRACT if not hasattr(env.unwrapped, a)]
    if missing:
        env.close()
        raise ValueError(
            f"env {config.env_id!r} does not follow the design-space contract: no {missing}"
        )
    return env


@dataclass(frozen=True)
class CheckedConfig:
    """A config checked once against what it names (:func:`check_config`): the facts derived
    from it that need its method, its env or this machine, which :class:`CoDesign` and an
    application read instead of deriving them again.

    Attributes:
        config: the (self-validated) config.
        method: its method's spec (``get_method(config.method)``).
        env: the run's env (:func:`make_env`), which the loop takes and closes.
        device: the torch device ``config.device`` resolves to on this machine.
        initial_designs: ``config.initial_designs`` as the env validated them.
        design_sequence: ``config.design_sequence`` as the env validated them.
    """

    config: RunConfig
    method: MethodSpec
    env: gym.Env
    device: str
    initial_designs: list[np.ndarray]
    design_sequence: list[np.ndarray]

    @property
    def follows_sequence(self) -> bool:
        """Whether the later designs come from ``design_sequence`` instead of a search."""
        return _follows_sequence(self.method, self.config)


def _follows_sequence(method: MethodSpec, config: RunConfig) -> bool:
    return method.search == "sequence" or bool(config.design_sequence)


def _checked_designs(
    env: gym.Env, config: RunConfig, method: MethodSpec
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The config's initial designs and design sequence, validated by the env."""
    checked: dict[str, list[np.ndarray]] = {}
    for key in ("initial_designs", "design_sequence"):
        checked[key] = []
        for i, morph in enumerate(getattr(config, key)):
            try:
                checked[key].append(env.unwrapped.validate_morph(morph))
            except ValueError as err:
                raise ValueError(f"{key}[{i}] for {config.env_id}: {err}") from None
    later = config.design_iterations - config.n_initial_designs
    if _follows_sequence(method, config) and len(checked["design_sequence"]) < later:
        raise ValueError(
            f"design_sequence has {len(checked['design_sequence'])} designs; method "
            f"{config.method!r} needs one per later iteration ({later})"
        )
    return checked["initial_designs"], checked["design_sequence"]


def check_config(config: RunConfig) -> CheckedConfig:
    """Check what the config names, once per run, without building the networks: its method,
    its env and env_kwargs, its designs against the env's design space and its device; raise
    ``ValueError`` for anything :class:`CoDesign` would refuse. The config's own fields were
    checked when it was made (:class:`RunConfig`). ``CoDesign`` takes the result, so the env
    is built and the designs are checked once on the way into the loop."""
    method = get_method(config.method)
    env = make_env(config)
    try:
        initial, sequence = _checked_designs(env, config, method)
        device = resolve_device(config.device)
    except ValueError:
        env.close()
        raise
    return CheckedConfig(config, method, env, device, initial, sequence)


@dataclass
class Progress:
    """Where the run stands; part of every state dict."""

    iteration: int = 0
    episode: int = 0
    design: dict[str, Any] | None = None  # morph, source, surrogate of the current iteration
    best: dict[str, Any] | None = None
    env_steps: int = 0
    iteration_wall_s: float = 0.0
    search_s: float = 0.0
    study_save_s: float = 0.0
    trust_region: dict[str, Any] | None = None  # the trust-region guard's TrustRegion state


class CoDesignCallback(Protocol):
    """What :meth:`CoDesign.run` reports; an application persists it."""

    def on_episode(self, row: EpisodeRecord, chunk: Chunk) -> None:
        """A training episode finished: its table row and its transitions."""

    def on_design(self, record: DesignRecord, is_best: bool) -> None:
        """A design iteration finished: its record (``is_best``: the best so far)."""

    def on_probe(self, record: ProbeRecord) -> None:
        """With ``probe_designs``: the surrogate probe of the iteration about to be reported
        (just before its :meth:`on_design`). Optional: a callback without it gets none."""

    def should_stop(self) -> bool:
        """Asked after each episode and design: ``True`` stops :meth:`CoDesign.run` there."""


class CoDesign:
    """Algorithm 1 for one config: the env, the two networks, the design choice.

    Args:
        config: the run's config, or what :func:`check_config` made of it (a bare config is
            checked here).
        device: torch device (the config's, resolved by :func:`check_config`, when ``None``).
        log_dir: folder of the SB3 loggers (``None``: no log files; later:
            ``trainer.set_log_dir``).
        study_storage: Optuna storage of the per-iteration design searches (``None``: in
            memory); each study is named ``iteration-NNN`` with ``study_prefix`` before it.

    Raises:
        ValueError: for an invalid env, initial design, design sequence or device.
    """

    def __init__(
        self,
        config: RunConfig | CheckedConfig,
        *,
        device: str | None = None,
        log_dir: Any = None,
        study_storage: str | None = None,
        study_prefix: str = "",
    ) -> None:
        checked = check_config(config) if isinstance(config, RunConfig) else config
        config = checked.config
        self.env, self.config, self.method = checked.env, config, checked.method
        self.sampler = self.method.sampler or config.search_sampler
        try:
            self.device = checked.device if device is None else resolve_device(device)
        except ValueError:
            self.env.close()
            raise
        self.space = self.env.unwrapped.morph_space
        self.names = tuple(self.env.unwrapped.morph_names)
        self.initial_designs = checked.initial_designs
        self.design_sequence = checked.design_sequence
        # Whether the later designs come from design_sequence instead of a search.
        self.follows_sequence = checked.follows_sequence
        self.study_storage, self.study_prefix = study_storage, study_prefix
        np.random.seed(config.seed)
        th.manual_seed(config.seed)
        self.trainer = ConcurrentTrainer(self.env, self.method, config, self.device, log_dir)
        self.progress = Progress()
        self.probe = None
        if config.probe_designs:
            held_out = probe_designs(
                config.env_id, self.space.low, self.space.high, config.probe_designs
            )
            if callable(getattr(self.space, "round", None)):  # a mixed space: on its grid
                held_out = self.space.round(held_out)
            self.probe = SurrogateProbe(
                held_out,
                lambda: make_env(config),
                gamma=config.gamma,
                n_states=config.surrogate_states,
                seed=config.seed,
            )

    # ------------------------------------------------------------------ state
    def state_dict(self) -> dict[str, Any]:
        """Progress, networks, optimisers, beta and every RNG: tensors and plain values only
        (``torch.load(weights_only=True)`` reads it)."""
        kind, keys, pos, has_gauss, cached = np.random.get_state()
        return {
            "progress": dataclasses.asdict(self.progress),
            "trainer": self.trainer.state_dict(),
            "rng": {
                "numpy": {
                    "kind": kind,
                    "keys": th.as_tensor(keys.astype(np.int64)),
                    "pos": int(pos),
                    "has_gauss": int(has_gauss),
                    "cached": float(cached),
                },
                "torch": th.get_rng_state(),
            },
        }

    def load_state_dict(self, state: dict[str, Any], chunks: Any = ()) -> None:
        """Restore :meth:`state_dict`; ``chunks`` yields ``(iteration, chunk)`` of every
        episode the state covers, in order, from which the buffers are rebuilt."""
        self.progress = Progress(**state["progress"])
        self.trainer.load_state_dict(state["trainer"])
        p = self.progress
        keep_all = not self.config.clear_ind_buffer  # D_ind holds every design's episodes
        for iteration, chunk in chunks:
            self.trainer.add_chunk(
                chunk,
                current_design=keep_all or (iteration == p.iteration and p.design is not None),
            )
        if p.design is not None:
            self.env.unwrapped.set_morph(p.design["morph"])
        rng = state["rng"]["numpy"]
        np.random.set_state(
            (
                rng["kind"],
                rng["keys"].numpy().astype(np.uint32),
                rng["pos"],
                rng["has_gauss"],
                rng["cached"],
            )
        )
        th.set_rng_state(state["rng"]["torch"])

    # ------------------------------------------------------------------ schedule
    def episodes_for(self, iteration: int) -> int:
        cfg = self.config
        return (
            cfg.initial_episodes if iteration < cfg.n_initial_designs else cfg.episodes_per_design
        )

    @property
    def total_episodes(self) -> int:
        return sum(self.episodes_for(i) for i in range(self.config.design_iterations))

    @property
    def done_episodes(self) -> int:
        p = self.progress
        return sum(self.episodes_for(i) for i in range(p.iteration)) + p.episode

    @property
    def finished(self) -> bool:
        return self.progress.iteration >= self.config.design_iterations

    # ------------------------------------------------------------------ design choice
    def _search_of(self, iteration: int) -> SearchSpec | None:
        """The search that proposes the design of ``iteration`` (None: an initial design)."""
        cfg = self.config
        if iteration < cfg.n_initial_designs:
            return None
        if self.follows_sequence:
            return SEARCHES["sequence"]
        if cfg.alternate_random_designs and (iteration - cfg.n_initial_designs) % 2 == 1:
            return SEARCHES["random"]
        return SEARCHES[self.method.search]

    def _initial_design(self, iteration: int, rng: np.random.Generator) -> np.ndarray:
        """The listed initial design; past the list the config's initial_design_rule (its
        default: the default design, then uniform draws)."""
        if iteration < len(self.initial_designs):
            return self.initial_designs[iteration]
        rule = self.config.initial_design_rule
        if rule != DEFAULT_RULE:
            n, seed = (
                self.config.n_initial_designs,
                derive_seed(self.config.seed, 0, _INITIAL_SEED_OFFSET),
            )
            return drawn_initial_designs(rule, n, self.space.low, self.space.high, seed)[iteration]
        if iteration == 0 and not self.initial_designs:
            return self.env.unwrapped.default_morph.copy()
        return rng.uniform(self.space.low, self.space.high)

    def choose_design(self, iteration: int) -> dict[str, Any]:
        """The design of ``iteration``, its source and the surrogate's prediction for it."""
        cfg = self.config
        rng = np.random.default_rng(derive_seed(cfg.seed, iteration, 1))
        start = time.perf_counter()
        surrogate = None
        if len(self.trainer.d_init):
            surrogate = self.trainer.surrogate(cfg.surrogate_states, rng)
        search = self._search_of(iteration)
        if search is not None and search.needs_surrogate and surrogate is None:
            search = SEARCHES["random"]  # nothing to score designs with yet
        request = SearchRequest(
            config=cfg,
            iteration=iteration,
            low=self.space.low,
            high=self.space.high,
            names=self.names,
            rng=rng,
            seed=derive_seed(cfg.seed, iteration, 2),
            surrogate=surrogate,
            sequence=self.design_sequence,
            storage=self.study_storage,
            study_name=f"{self.study_prefix}iteration-{iteration:03d}",
            sampler=self.sampler,
            user_attrs={
                **{k: getattr(cfg, k) for k in RUN_KEYS},
                "iteration": iteration,
                "objective": "Q-surrogate of the population network (Eq. 10)",
            },
        )
        if search is not None and search.needs_surrogate:
            self._guard(request)
        if search is None:
            source, morph = SOURCE_INITIAL, self._initial_design(iteration, rng)
        else:
            source, morph = search.source, search.propose(request)
        morph = np.clip(morph, self.space.low, self.space.high)
        if callable(getattr(self.space, "round", None)):
            # A mixed space (c2envs' MixedBox: stepped or categorical variables): the nearest
            # valid design, so random and initial draws are on the grid too.
            morph = self.space.round(morph)
        morph = self.env.unwrapped.validate_morph(morph)
        predicted = None if surrogate is None else float(surrogate(morph[None])[0])
        self.progress.search_s = time.perf_counter() - start
        self.progress.study_save_s = request.timing_s.get("save", 0.0)
        return {"morph": morph.tolist(), "source": source, "surrogate": predicted}

    def _guard(self, request: SearchRequest) -> None:
        """Apply the config's ``design_guard`` to a surrogate-based search's request
        (:mod:`c2algos.codesign.guard`); the design record's ``surrogate`` stays Q1's."""
        cfg, p = self.config, self.progress
        spec = get_guard(cfg.design_guard)
        if not (spec.lcb or spec.trust_region):
            return
        region = None
        if spec.trust_region:
            region = TrustRegion.from_config(cfg)
            if p.trust_region is not None:
                region = TrustRegion(**p.trust_region)
            region.pending = True
            p.trust_region = region.state_dict()
        incumbent = None if p.best is None else np.array([p.best["morph"][n] for n in self.names])
        request.surrogate, request.low, request.high = guarded_search(
            cfg.design_guard,
            request.surrogate,
            request.low,
            request.high,
            k=cfg.guard_lcb_k,
            region=region,
            incumbent=incumbent,
        )

    # ------------------------------------------------------------------ the loop
    def run(self, callback: CoDesignCallback) -> bool:
        """Run (or continue) to the last design iteration; ``False`` if the callback stopped it."""
        while not self.finished:
            if not self._run_iteration(callback):
                return False
        return True

    def _run_iteration(self, callback: CoDesignCallback) -> bool:
        cfg, p, trainer = self.config, self.progress, self.trainer
        mark = time.perf_counter()
        if p.design is None:
            trainer.timing.clear()
            p.iteration_wall_s = 0.0
            p.design = self.choose_design(p.iteration)
            trainer.start_design(np.asarray(p.design["morph"]))
        while p.episode < self.episodes_for(p.iteration):
            warmup = p.episode < cfg.pop_warmup_episodes and trainer.population is not None
            chunk = trainer.train_episode(
                derive_seed(cfg.seed, p.iteration, p.episode),
                collector="population" if warmup else "individual",
                update=not warmup,
            )
            row = EpisodeRecord(
                iteration=p.iteration,
                episode=p.episode,
                return_=float(chunk["episode_return"]),
                length=int(chunk["episode_length"]),
                beta=trainer.beta,
                collector="population" if warmup else "individual",
            )
            p.episode += 1
            p.env_steps += row.length
            now = time.perf_counter()
            p.iteration_wall_s += now - mark
            mark = now
            callback.on_episode(row, chunk)
            if callback.should_stop():
                return False
        record = self._evaluate_design()
        record.wall_time_s = p.iteration_wall_s + time.perf_counter() - mark
        on_probe = getattr(callback, "on_probe", None)
        if self.probe is not None and on_probe is not None:
            on_probe(
                self.probe.measure(
                    trainer.surrogate_model,
                    trainer.d_init.sample_tensor,
                    trainer.morph_slice,
                    p.iteration,
                )
            )
        is_best = p.best is None or record.eval_return > p.best["eval_return"]
        if p.trust_region is not None and p.trust_region["pending"]:
            region = TrustRegion(**p.trust_region)
            region.update(improved=is_best)
            p.trust_region = region.state_dict()
        if is_best:
            p.best = record.best()
        p.iteration += 1
        p.episode = 0
        p.design = None
        callback.on_design(record, is_best)
        return not callback.should_stop()

    def _evaluate_design(self) -> DesignRecord:
        cfg, p, trainer = self.config, self.progress, self.trainer
        start = time.perf_counter()
        seeds = eval_seeds(cfg, p.iteration)
        episodes = trainer.evaluate_episodes(seeds)
        returns = [float(e["episode_return"]) for e in episodes]
        population = None
        if cfg.eval_population and trainer.population is not None:
            population = trainer.evaluate(seeds, model=trainer.population)
        return DesignRecord(
            iteration=p.iteration,
            morph=dict(zip(self.names, p.design["morph"], strict=True)),
            source=p.design["source"],
            surrogate=p.design["surrogate"],
            eval_return=float(np.mean(returns)),
            eval_returns=returns,
            eval_seeds=seeds,
            eval_reward_terms=[e["reward_terms"] for e in episodes],
            eval_return_population=None if population is None else float(np.mean(population)),
            episodes=self.episodes_for(p.iteration),
            env_steps=p.env_steps,
            timing_s={
                # The rollouts of the iteration (training and evaluation episodes), and of
                # that time the policy's action choice and the env's steps.
                "env_steps": trainer.timing["env_s"],
                "rollout_inference": trainer.timing["inference_s"],
                "rollout_physics": trainer.timing["physics_s"],
                "individual_updates": trainer.timing["ind_update_s"],
                "population_updates": trainer.timing["pop_update_s"],
                "surrogate_and_search": p.search_s,
                "study_save": p.study_save_s,
                "evaluation": time.perf_counter() - start,
            },
        )

    def close(self) -> None:
        self.trainer.close()
        self.env.close()
        if self.probe is not None:
            self.probe.close()
