"""Run configuration: named profiles (data files), overrides and validation.

A profile is a TOML file in ``c2algos/profiles`` (``smoke``, ``quick``, ``paper``) or any path
to a file with the same keys. :func:`resolve_config` merges profile, command-line overrides and
run identity (env, method, seed) into one :class:`RunConfig`, validated before any training.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SAMPLERS = ("gp-ucb", "gp-logei", "tpe", "cmaes", "random")
BETA_RULES = ("paper", "zhao", "fixed")


def available_profiles() -> tuple[str, ...]:
    """Names of the profiles shipped with the package."""
    folder = resources.files("c2algos") / "profiles"
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


@dataclass
class RunConfig:
    """Everything that determines a co-design run (saved as ``config.json``)."""

    env_id: str
    method: str
    seed: int
    profile: str
    device: str = "auto"
    description: str = ""
    # schedule
    episode_length: int = 1000
    design_iterations: int = 20
    n_initial_designs: int = 5
    initial_episodes: int = 300
    episodes_per_design: int = 100
    ind_updates_per_episode: int = 1000
    pop_updates_per_episode: int = 250
    pop_warmup_episodes: int = 3  # Coadapt: episodes per design collected by the population
    # TD3 family (appendix table)
    batch_size: int = 256
    net_arch: list[int] = field(default_factory=lambda: [256, 256])
    learning_rate: float = 3e-4
    gamma: float = 0.99
    tau: float = 0.005
    policy_delay: int = 1
    target_policy_noise: float = 0.2
    target_noise_clip: float = 0.5
    exploration_noise: float = 0.1
    ind_buffer_size: int = 1_000_000
    pop_buffer_size: int = 10_000_000
    init_buffer_size: int = 1_000_000
    # behaviour cloning (Eqs. 9, 12, 13)
    alpha: float = 0.4
    beta_init: float = 0.4
    beta_kp: float = 3e-5
    beta_kd: float = 8e-5
    beta_min: float = 0.0
    beta_max: float = 1.0
    beta_target_return_per_step: dict[str, float] = field(default_factory=dict)
    # design search
    search_sampler: str = "gp-ucb"
    search_random_steps: int = 30
    search_bo_steps: int = 30
    ucb_kappa: float = 2.576
    surrogate_states: int = 32
    pso_particles: int = 700
    pso_iterations: int = 250
    pso_c1: float = 0.5
    pso_c2: float = 0.3
    pso_w: float = 0.9
    # evaluation
    eval_episodes: int = 5
    initial_designs: dict[str, list[list[float]]] = field(default_factory=dict)

    @property
    def beta_target_return(self) -> float:
        """R_target for this env: reward per step x episode length (0 if not given)."""
        return self.beta_target_return_per_step.get(self.env_id, 0.0) * self.episode_length

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first invalid key and its allowed values."""
        positive_ints = (
            "episode_length",
            "design_iterations",
            "initial_episodes",
            "episodes_per_design",
            "batch_size",
            "policy_delay",
            "ind_buffer_size",
            "pop_buffer_size",
            "init_buffer_size",
            "search_random_steps",
            "surrogate_states",
            "pso_particles",
            "pso_iterations",
            "eval_episodes",
        )
        for key in positive_ints:
            _check_int(key, getattr(self, key), low=1)
        for key in (
            "n_initial_designs",
            "ind_updates_per_episode",
            "pop_updates_per_episode",
            "pop_warmup_episodes",
            "search_bo_steps",
        ):
            _check_int(key, getattr(self, key), low=0)
        _check_int("seed", self.seed, low=0)
        if self.n_initial_designs > self.design_iterations:
            raise ValueError(
                f"n_initial_designs = {self.n_initial_designs} must be <= design_iterations "
                f"= {self.design_iterations}"
            )
        for key, low, high in (
            ("learning_rate", 0.0, 1.0),
            ("gamma", 0.0, 1.0),
            ("tau", 0.0, 1.0),
        ):
            _check_float(key, getattr(self, key), low, high, open_low=True)
        for key in (
            "target_policy_noise",
            "target_noise_clip",
            "exploration_noise",
            "alpha",
            "beta_kp",
            "beta_kd",
            "ucb_kappa",
            "pso_c1",
            "pso_c2",
            "pso_w",
        ):
            _check_float(key, getattr(self, key), 0.0, float("inf"))
        _check_float("beta_min", self.beta_min, 0.0, float("inf"))
        _check_float("beta_max", self.beta_max, self.beta_min, float("inf"))
        _check_float("beta_init", self.beta_init, self.beta_min, self.beta_max)
        if not self.net_arch or not all(isinstance(n, int) and n > 0 for n in self.net_arch):
            raise ValueError(
                f"net_arch = {self.net_arch!r} must be a non-empty list of positive ints"
            )
        if self.search_sampler not in SAMPLERS:
            raise ValueError(f"search_sampler = {self.search_sampler!r} must be one of {SAMPLERS}")
        if self.device not in ("auto", "cpu", "cuda") and not self.device.startswith("cuda:"):
            raise ValueError(f"device = {self.device!r} must be auto, cpu or cuda")


def _check_int(key: str, value: Any, low: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or value < low:
        raise ValueError(f"{key} = {value!r} must be an integer >= {low}")


def _check_float(key: str, value: Any, low: float, high: float, open_low: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{key} = {value!r} must be a number in [{low}, {high}]")
    if value < low or value > high or (open_low and value == low):
        bracket = "(" if open_low else "["
        raise ValueError(f"{key} = {value!r} is outside the allowed range {bracket}{low}, {high}]")


def load_profile(profile: str) -> tuple[str, dict[str, Any]]:
    """Return ``(name, values)`` of a shipped profile name or of a TOML file path."""
    path = Path(profile)
    if path.suffix == ".toml" and path.is_file():
        return path.stem, tomllib.loads(path.read_text())
    if profile not in available_profiles():
        raise ValueError(
            f"unknown profile {profile!r}: choose one of {list(available_profiles())} "
            "or give the path of a .toml profile file"
        )
    text = (resources.files("c2algos") / "profiles" / f"{profile}.toml").read_text()
    return profile, tomllib.loads(text)


def parse_override(item: str) -> tuple[str, Any]:
    """``"key=value"`` -> ``(key, value)``, the value parsed as TOML (falls back to a string)."""
    if "=" not in item:
        raise ValueError(f"override {item!r} must have the form KEY=VALUE")
    key, raw = (s.strip() for s in item.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def resolve_config(
    env_id: str,
    method: str,
    profile: str = "smoke",
    seed: int = 0,
    device: str = "auto",
    overrides: dict[str, Any] | None = None,
) -> RunConfig:
    """Merge a profile and overrides into a validated :class:`RunConfig`."""
    name, values = load_profile(profile)
    values = {**values, **(overrides or {})}
    known = {f.name for f in dataclasses.fields(RunConfig)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown config key(s) {unknown}; known keys: {sorted(known)}")
    config = RunConfig(
        env_id=env_id, method=method, seed=seed, profile=name, device=device, **values
    )
    config.validate()
    return config


def config_from_json(path: Path) -> RunConfig:
    """Read back the ``config.json`` of a run directory."""
    return RunConfig(**json.loads(Path(path).read_text()))
