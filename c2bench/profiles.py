"""Profiles, per-env facts and overrides: everything that turns a command line into a config.

A profile is a TOML file in ``c2bench/profiles`` (``smoke``, ``quick``, ``tenth``, ``paper``)
or any path to such a file; it lists only the :class:`~c2algos.codesign.RunConfig` fields that
differ from their defaults (the paper's values). Facts about an env that every profile shares
(its fixed initial designs and the R_target of Eq. 13 per step) live once, in
``c2bench/profiles/envs.toml``; the fixed initial designs are the default
``initial_design_rule``'s, and a run that names another rule draws them all by that rule.
:func:`resolve_config` merges, in this order: the defaults, the env's facts, the profile, the
method's own settings (``MethodSpec.settings``), the overrides and the run's identity, and
validates the result. The profile's name and description label the
run (:class:`~c2bench.run_settings.RunSettings`); the algorithms never read them.
"""

from __future__ import annotations

import re
import sys
from importlib import resources
from pathlib import Path
from typing import Any

from c2algos.codesign import get_method
from c2algos.codesign.config import MAX_INT, RunConfig, short_repr
from c2algos.codesign.records import RUN_KEYS
from c2bench.run_settings import RunSettings

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ENV_TABLE = "envs.toml"
# The profile of `c2 run` and of resolve_config when none is named: a run of a minute or two.
# (A RunConfig built without any profile has the paper's values; a run of it is labelled
# "custom": c2bench.run_settings.UNPROFILED.)
DEFAULT_PROFILE = "smoke"
# Set by the command line's own flags, never by a profile or an override.
IDENTITY_KEYS = (*RUN_KEYS, "profile", "device", "env_kwargs")


def _profile_folder():
    return resources.files("c2bench") / "profiles"


def available_profiles() -> tuple[str, ...]:
    """Names of the profiles shipped with the package."""
    return tuple(
        sorted(
            p.name[:-5]
            for p in _profile_folder().iterdir()
            if p.name.endswith(".toml") and p.name != ENV_TABLE
        )
    )


def load_profile(profile: str) -> tuple[str, dict[str, Any]]:
    """``(name, values)`` of a shipped profile name or of a ``.toml`` file path (its
    ``description`` among the values)."""
    path = Path(profile)
    if path.suffix == ".toml" and path.is_file():
        name, values = path.stem, _read_profile_file(path)
    elif profile in available_profiles():
        name, values = profile, _read_profile_file(_profile_folder() / f"{profile}.toml")
    elif path.suffix == ".toml" or len(path.parts) > 1:  # meant as a file: say what is wrong
        what = "is not a file" if path.exists() else "does not exist"
        raise ValueError(
            f"profile file {profile!r} {what} (relative to {Path.cwd()}); the shipped "
            f"profiles are {list(available_profiles())}"
        )
    else:
        raise ValueError(
            f"unknown profile {profile!r}: choose one of {list(available_profiles())} "
            "or give the path of a .toml profile file"
        )
    misplaced = sorted(set(values) & set(IDENTITY_KEYS))
    if misplaced:
        raise ValueError(f"profile {name!r} sets {misplaced}: these are command-line flags")
    return name, values


def _read_profile_file(path: Any) -> dict[str, Any]:
    """The TOML table of a profile file; ``ValueError`` naming the file (and the line of a
    syntax error, which shows its key) if it is not UTF-8 or not TOML."""
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(
            f"profile file {path}: not UTF-8 text (byte {data[err.start]:#04x} at offset "
            f"{err.start}); save it as UTF-8"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"profile file {path}: not valid TOML: {err}{_where(text, err)}") from None


def _where(text: str, err: Exception) -> str:
    """``: 'alpha = 0.3x'``, the line (cut) where tomllib reports an error."""
    found = re.search(r"at line (\d+)", str(err))
    lines = text.splitlines()
    if not found or not 1 <= int(found.group(1)) <= len(lines):
        return ""
    return f": {short_repr(lines[int(found.group(1)) - 1].strip())}"


def env_facts(env_id: str) -> dict[str, Any]:
    """Config values of ``envs.toml`` for ``env_id`` (``module:Id`` ids look up ``Id``)."""
    table = tomllib.loads((_profile_folder() / ENV_TABLE).read_text())
    return dict(table.get(env_id.rsplit(":", 1)[-1], {}))


def parse_value(raw: str) -> Any:
    """A command-line value parsed as TOML (``3``, ``[64, 64]``, ``true``, ``"a"``); bare
    words that are no TOML value are taken as strings (``tpe``)."""
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def parse_assignment(item: str, what: str = "override") -> tuple[str, Any]:
    """``"key=value"`` -> ``(key, value)`` with the value parsed by :func:`parse_value`."""
    if "=" not in item:
        raise ValueError(f"{what} {item!r} must have the form KEY=VALUE")
    key, raw = (s.strip() for s in item.split("=", 1))
    return key, parse_value(raw)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _as_float(value: Any) -> float | None:
    """``value`` as a finite float, or ``None`` (NaN, an infinity, an int beyond floats)."""
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if abs(number) < float("inf") else None


def resolve_run(
    env_id: str,
    method: str,
    profile: str = DEFAULT_PROFILE,
    seed: int = 0,
    device: str = "auto",
    overrides: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> RunSettings:
    """Merge defaults, env facts, a profile and overrides into a validated config, labelled
    with the profile's name and description.

    Raises ``ValueError`` for an unknown profile or key, an override of an identity key (use
    its flag), and any invalid value, before anything is written.
    """
    name, values = load_profile(profile)
    description = values.pop("description", "")  # a label (RunSettings checks it), no field
    overrides = dict(overrides or {})
    flags = sorted(set(overrides) & set(IDENTITY_KEYS))
    if flags:
        hint = ", ".join(f"--{k.replace('_id', '').replace('_', '-')}" for k in flags)
        raise ValueError(f"{flags} cannot be overridden: use the command-line flag(s) {hint}")
    settings = dict(get_method(method).settings)
    facts = env_facts(env_id)
    chosen = {**values, **settings, **overrides}
    if (
        chosen.get("initial_design_rule", RunConfig.initial_design_rule)
        != RunConfig.initial_design_rule
    ):
        facts.pop("initial_designs", None)  # the env's fixed designs belong to the default rule
    merged = {**facts, **chosen}
    per_step = merged.pop("beta_target_return_per_step", None)
    if per_step is not None and "beta_target_return" not in {**values, **settings, **overrides}:
        if not _is_number(per_step) or _as_float(per_step) is None:
            raise ValueError(
                f"beta_target_return_per_step = {short_repr(per_step)} must be a finite number"
            )
        length = merged.get("episode_length", RunConfig.episode_length)
        # Else the validation below names episode_length (an int of 400 digits overflowed).
        if _is_number(length) and abs(length) <= MAX_INT:
            merged["beta_target_return"] = _as_float(per_step) * length
    identity = {"env_id": env_id, "method": method, "seed": seed, "device": device}
    config = RunConfig.from_dict({**merged, **identity, "env_kwargs": dict(env_kwargs or {})})
    return RunSettings(config, name, description)


def resolve_config(*args: Any, **kwargs: Any) -> RunConfig:
    """The algorithm config of :func:`resolve_run`: the same arguments, the same errors."""
    return resolve_run(*args, **kwargs).config
