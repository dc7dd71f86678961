"""Experiment files: which groups of envs x methods x seeds a benchmark sweep runs, and where.

An experiment file is TOML (``.toml``) or YAML (``.yaml``/``.yml``). Its top level holds
``name`` (required, the leaderboard's title), ``description`` (optional) and either the run
keys below (one group of runs) or ``groups``: a table of named groups, each a table of run
keys. Run keys at the top level are then defaults of every group; a group replaces them, except
the tables ``overrides``, ``env_kwargs`` and ``method_overrides``, which it merges key by key.

================  ========  =====================================================================
run key           required  value
================  ========  =====================================================================
profile           yes       profile of every run (``c2 run --profile``: ``smoke``, ``quick``,
                            ``tenth``, ``paper`` or the path of a profile ``.toml``)
envs              yes       non-empty list of env ids, e.g. ``["C2HalfCheetah-v0"]``
methods           yes       non-empty list of registered methods (``c2algos.codesign.METHODS``)
seeds             yes       a count ``n`` (seeds ``0 .. n-1``) or a list of distinct ints >= 0
overrides         no        table of config keys given to every run (``--override KEY=VALUE``)
method_overrides  no        ``[method_overrides.METHOD]`` tables of config keys for one method
                            only: the one way to give a method other settings than the others
env_kwargs        no        table of env constructor arguments (``--env-kwargs KEY=VALUE``)
compare           no        list of ``[method_a, method_b]`` pairs for the p-values; default:
                            the paper's pairs of which both methods are listed
ablation          no        ``population``, ``initialisation`` or ``networks``: the group runs
                            that ablation of the paper (:data:`~c2bench.leaderboard.paper_table.
                            PAPER_ABLATIONS`) and the report draws its figure
description       no        (groups only) one line shown in the report
reference_group   no        (groups only) the name of another group whose protocol this group
                            repeats with one change (a control arm): the report puts this
                            group's runs into that group's tables as ``THIS/METHOD``; ``compare``
                            names that group's methods ``OTHER/METHOD`` and defaults to each
                            method here against each method there
================  ========  =====================================================================

Values of ``overrides``, ``method_overrides`` and ``env_kwargs`` are numbers, booleans,
strings or lists of them; they reach ``c2 run`` as JSON text, which is a valid TOML value.
Any other key, an empty list, or a value of the wrong type raises ``ValueError`` naming the
file, the group and the key. With ``check_names`` the names are checked against the method
registry, the shipped profiles and Gymnasium's registry, and every run's config is resolved
(:func:`c2bench.profiles.resolve_config`), so a bad override is refused before anything runs.

Layout of a sweep directory ``OUT`` (:func:`run_dir_for`)::

    OUT/experiment.json                         the resolved experiment (read by the report)
    OUT/runs/ENV/METHOD/seedS/                  a run of an experiment without groups
    OUT/runs/GROUP/ENV/METHOD/seedS/            a run of group GROUP
"""

from __future__ import annotations

import importlib
import json
import math
import re
import sys
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from c2bench.leaderboard.paper_table import PAPER_ABLATIONS, PAPER_COMPARISONS
from c2bench.profiles import IDENTITY_KEYS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

EXPERIMENT_JSON = "experiment.json"  # the resolved experiment, beside the runs of a sweep
RUN_KEYS = (
    "profile",
    "envs",
    "methods",
    "seeds",
    "overrides",
    "method_overrides",
    "env_kwargs",
    "compare",
    "ablation",
)
_REQUIRED_RUN_KEYS = ("profile", "envs", "methods", "seeds")
_TOP_KEYS = ("name", "description", "groups")
_GROUP_ONLY_KEYS = ("description", "reference_group")
_MERGED_TABLES = ("overrides", "env_kwargs")
_GROUP_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

# Builds the ValueError for a key: ``fail(key, message)``.
_Fail = Callable[[str, str], ValueError]


@dataclass(frozen=True)
class Group:
    """One group of runs: the grid ``envs x methods x seeds`` at one profile and settings.

    ``name`` is ``""`` for an experiment file without ``groups`` (its runs sit directly under
    ``OUT/runs``).
    """

    name: str
    profile: str
    envs: tuple[str, ...]
    methods: tuple[str, ...]
    seeds: tuple[int, ...]
    overrides: dict[str, Any] = field(default_factory=dict)
    method_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    compare: tuple[tuple[str, str], ...] = ()
    ablation: str | None = None
    description: str = ""
    reference_group: str | None = None

    def config_overrides(self, method: str) -> dict[str, Any]:
        """The config keys of ``method``'s runs: the group's, then the method's own."""
        return {**self.overrides, **self.method_overrides.get(method, {})}


@dataclass(frozen=True)
class Experiment:
    """A validated experiment: its groups, in file order."""

    name: str
    groups: tuple[Group, ...]
    description: str = ""

    def group(self, name: str) -> Group:
        for group in self.groups:
            if group.name == name:
                return group
        raise KeyError(name)

    @property
    def grouped(self) -> bool:
        """Whether the file has named groups (their runs sit under ``OUT/runs/GROUP``)."""
        return any(g.name for g in self.groups)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (written beside the runs as ``experiment.json``)."""
        groups = [json.loads(json.dumps(asdict(g))) for g in self.groups]
        head = {"name": self.name, "description": self.description}
        if not self.grouped:
            (only,) = groups
            for key in ("name", *_GROUP_ONLY_KEYS):
                only.pop(key)
            return {**head, **only}
        return {**head, "groups": {g.pop("name"): g for g in groups}}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Experiment:
        """Inverse of :meth:`to_dict` (no registry checks: the runs already exist)."""
        return parse_experiment(data, source="experiment.json", check_names=False)


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep. ``overrides`` and ``env_kwargs`` hold ``(key, JSON text)`` pairs."""

    group: str
    env_id: str
    method: str
    seed: int
    profile: str
    run_dir: Path
    overrides: tuple[tuple[str, str], ...] = ()
    env_kwargs: tuple[tuple[str, str], ...] = ()

    @property
    def label(self) -> str:
        return "/".join([*filter(None, [self.group]), self.env_id, self.method, f"seed{self.seed}"])

    def command(self, base: list[str], resume: bool) -> list[str]:
        """The ``c2 run`` command line of this run after ``base`` (the ``c2`` program)."""
        cmd = [*base, "run", "--env", self.env_id, "--method", self.method]
        cmd += ["--profile", self.profile, "--seed", str(self.seed), "--out", str(self.run_dir)]
        # --no-progress: a progress bar redrawn in bench.log would bury the messages.
        cmd += ["--resume", "--no-progress"] if resume else ["--no-progress"]
        for key, text in self.overrides:
            cmd += ["--override", f"{key}={text}"]
        for key, text in self.env_kwargs:
            cmd += ["--env-kwargs", f"{key}={text}"]
        return cmd


def run_dir_for(out: Path | str, group: str, env_id: str, method: str, seed: int) -> Path:
    """``OUT/runs/[GROUP/]ENV/METHOD/seedS``."""
    return Path(out, "runs", *filter(None, [group]), env_id, method, f"seed{seed}")


def encode_value(value: Any) -> str:
    """``value`` as the text of ``--override KEY=VALUE``: JSON, which TOML parses back."""
    return json.dumps(value, allow_nan=False)


def plan_runs(experiment: Experiment, out: Path | str) -> list[RunSpec]:
    """Every run of the experiment: group, then env, method and seed, in file order."""
    return [
        RunSpec(
            group=g.name,
            env_id=env_id,
            method=method,
            seed=seed,
            profile=g.profile,
            run_dir=run_dir_for(out, g.name, env_id, method, seed),
            overrides=tuple((k, encode_value(v)) for k, v in g.config_overrides(method).items()),
            env_kwargs=tuple((k, encode_value(v)) for k, v in g.env_kwargs.items()),
        )
        for g in experiment.groups
        for env_id in g.envs
        for method in g.methods
        for seed in g.seeds
    ]


def default_compare(methods: tuple[str, ...], ablation: str | None = None) -> tuple:
    """The paper's pairs of which both methods are in ``methods`` (an ablation's own pairs)."""
    pairs = PAPER_ABLATIONS[ablation].claims if ablation else PAPER_COMPARISONS
    return tuple((a, b) for a, b in pairs if a in methods and b in methods)


def load_experiment(path: str | Path) -> Experiment:
    """Read and validate a TOML or YAML experiment file."""
    path = Path(path)
    text = path.read_text()
    if path.suffix == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"{path}: not valid TOML ({err})") from None
    elif path.suffix in (".yaml", ".yml"):
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ValueError(f"{path}: not valid YAML ({err})") from None
    else:
        raise ValueError(f"{path}: experiment files are .toml, .yaml or .yml")
    return parse_experiment(data, source=str(path))


def parse_experiment(
    data: Any, source: str = "<experiment>", check_names: bool = True
) -> Experiment:
    """Validate the parsed content of an experiment file; see the module docstring."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: the top level must be a table of keys")
    unknown = sorted(set(data) - set(_TOP_KEYS) - set(RUN_KEYS))
    if unknown:
        raise ValueError(
            f"{source}: unknown key(s) {unknown}; allowed: {list(_TOP_KEYS + RUN_KEYS)}"
        )
    if "name" not in data:
        raise ValueError(f"{source}: missing key(s) ['name']")
    if not isinstance(data["name"], str) or not data["name"].strip():
        raise ValueError(f"{source}: key 'name': expected a non-empty string")
    if not isinstance(data.get("description", ""), str):
        raise ValueError(f"{source}: key 'description': expected a string")
    defaults = {k: data[k] for k in RUN_KEYS if k in data}
    if "groups" not in data:
        groups = [_parse_group("", defaults, source, check_names)]
    else:
        tables = data["groups"]
        if not isinstance(tables, Mapping) or not tables:
            raise ValueError(f"{source}: key 'groups': expected a non-empty table of groups")
        groups = []
        for name, table in tables.items():
            where = f"{source}: group {name!r}"
            if not isinstance(name, str) or not _GROUP_NAME.match(name):
                raise ValueError(f"{where}: a group name is letters, digits, '_', '-' or '.'")
            if not isinstance(table, Mapping):
                raise ValueError(f"{where}: expected a table of run keys")
            extra = sorted(set(table) - set(RUN_KEYS) - set(_GROUP_ONLY_KEYS))
            if extra:
                raise ValueError(
                    f"{where}: unknown key(s) {extra}; allowed: {[*RUN_KEYS, *_GROUP_ONLY_KEYS]}"
                )
            reference = _reference_group(name, table.get("reference_group"), tables, where)
            groups.append(
                _parse_group(
                    name,
                    _merge(defaults, table),
                    where,
                    check_names,
                    reference=reference,
                    reference_methods=_methods_of(reference, defaults, tables),
                )
            )
    return Experiment(
        name=data["name"].strip(),
        description=str(data.get("description", "")).strip(),
        groups=tuple(groups),
    )


def _merge(defaults: Mapping[str, Any], table: Mapping[str, Any]) -> dict[str, Any]:
    merged = {**defaults, **table}
    for key in _MERGED_TABLES:
        if isinstance(defaults.get(key), Mapping) and isinstance(table.get(key), Mapping):
            merged[key] = {**defaults[key], **table[key]}
    if isinstance(defaults.get("method_overrides"), Mapping) and isinstance(
        table.get("method_overrides"), Mapping
    ):
        merged["method_overrides"] = {
            m: {**defaults["method_overrides"].get(m, {}), **table["method_overrides"].get(m, {})}
            for m in {**defaults["method_overrides"], **table["method_overrides"]}
        }
    return merged


def _reference_group(name: str, value: Any, tables: Mapping[str, Any], where: str) -> str | None:
    if value is None:  # experiment.json writes the field for every group
        return None
    if not isinstance(value, str) or value == name or value not in tables:
        others = sorted(t for t in tables if t != name)
        raise ValueError(
            f"{where}: key 'reference_group': {value!r} must name another group: one of {others}"
        )
    if isinstance(tables[value], Mapping) and tables[value].get("reference_group") is not None:
        raise ValueError(
            f"{where}: key 'reference_group': group {value!r} is itself a control arm of "
            f"{tables[value]['reference_group']!r}; name that group instead"
        )
    return value


def _methods_of(group: str | None, defaults: Mapping[str, Any], tables: Mapping) -> tuple:
    """``GROUP/METHOD`` for the methods of ``group`` (``()`` without one), as it lists them."""
    if group is None or not isinstance(tables[group], Mapping):
        return ()
    methods = _merge(defaults, tables[group]).get("methods")
    if not isinstance(methods, list):
        return ()  # the group's own parse names the error
    return tuple(f"{group}/{m}" for m in methods if isinstance(m, str))


def _parse_group(
    name: str,
    data: Mapping[str, Any],
    where: str,
    check_names: bool,
    reference: str | None = None,
    reference_methods: tuple[str, ...] = (),
) -> Group:
    missing = [key for key in _REQUIRED_RUN_KEYS if key not in data]
    if missing:
        raise ValueError(f"{where}: missing key(s) {missing}")

    def fail(key: str, message: str) -> ValueError:
        return ValueError(f"{where}: key {key!r}: {message}")

    if not isinstance(data["profile"], str) or not data["profile"].strip():
        raise fail("profile", f"expected a non-empty string, got {data['profile']!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise fail("description", f"expected a string, got {description!r}")
    envs = _string_list(data, "envs", fail)
    methods = _string_list(data, "methods", fail)
    ablation = data.get("ablation")
    if ablation is not None and ablation not in PAPER_ABLATIONS:
        raise fail("ablation", f"{ablation!r} must be one of {sorted(PAPER_ABLATIONS)}")
    method_overrides = data.get("method_overrides", {})
    if not isinstance(method_overrides, Mapping):
        raise fail("method_overrides", "expected [method_overrides.METHOD] tables")
    for method, table in method_overrides.items():
        if method not in methods:
            raise fail("method_overrides", f"{method!r} is not one of the methods {methods}")
        _values(table, f"method_overrides.{method}", fail)
    group = Group(
        name=name,
        profile=data["profile"],
        envs=envs,
        methods=methods,
        seeds=_seeds(data["seeds"], fail),
        overrides=_values(data.get("overrides", {}), "overrides", fail),
        method_overrides={m: dict(t) for m, t in method_overrides.items()},
        env_kwargs=_values(data.get("env_kwargs", {}), "env_kwargs", fail),
        compare=_compare(data.get("compare"), methods, ablation, fail, reference_methods),
        ablation=ablation,
        description=description.strip(),
        reference_group=reference,
    )
    if check_names:
        _check_names(group, fail)
    return group


def _string_list(data: Mapping[str, Any], key: str, fail: _Fail) -> tuple[str, ...]:
    value = data[key]
    if (
        not isinstance(value, list)
        or not value
        or not all(isinstance(v, str) and v for v in value)
        or len(set(value)) != len(value)
    ):
        raise fail(key, f"expected a non-empty list of distinct strings, got {value!r}")
    return tuple(value)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _seeds(value: Any, fail: _Fail) -> tuple[int, ...]:
    if _is_int(value) and value >= 1:
        return tuple(range(value))
    if (
        isinstance(value, list)
        and value
        and all(_is_int(v) and v >= 0 for v in value)
        and len(set(value)) == len(value)
    ):
        return tuple(value)
    raise fail(
        "seeds", f"expected a count >= 1 or a non-empty list of distinct ints >= 0, got {value!r}"
    )


def _plain(value: Any) -> bool:
    """A value ``c2 run`` takes: a finite number, a bool, a string or a list of them."""
    if isinstance(value, bool | int | str):
        return True
    if isinstance(value, float):
        return math.isfinite(value)
    return isinstance(value, list) and all(_plain(v) for v in value)


def _values(value: Any, key: str, fail: _Fail) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise fail(key, f"expected a table of KEY = VALUE, got {value!r}")
    for name, item in value.items():
        if not isinstance(name, str) or not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name):
            raise fail(key, f"bad key name {name!r}")
        if key != "env_kwargs" and name in IDENTITY_KEYS:
            raise fail(
                key,
                f"{name!r} is set by the experiment's envs, methods, seeds, profile "
                "and env_kwargs keys, not as a config override",
            )
        if not _plain(item):
            raise fail(
                key,
                f"{name} = {item!r}: a value must be a finite number, a bool, a string or a "
                "list of them",
            )
    return dict(value)


def _compare(
    value: Any,
    methods: tuple[str, ...],
    ablation: str | None,
    fail: _Fail,
    reference_methods: tuple[str, ...] = (),
) -> tuple[tuple[str, str], ...]:
    if value is None:
        against = tuple((m, r) for m in methods for r in reference_methods)
        return default_compare(methods, ablation) + against
    methods = methods + reference_methods
    if not isinstance(value, list):
        raise fail("compare", "expected a list of [method_a, method_b] pairs")
    pairs = []
    for pair in value:
        if not (
            isinstance(pair, list) and len(pair) == 2 and all(isinstance(m, str) for m in pair)
        ):
            raise fail("compare", f"expected a [method_a, method_b] pair, got {pair!r}")
        a, b = pair
        if a == b or a not in methods or b not in methods:
            raise fail(
                "compare",
                f"pair {pair!r} must name two different methods of {list(methods)}",
            )
        pairs.append((a, b))
    return tuple(pairs)


def _check_names(group: Group, fail: _Fail) -> None:
    """Names against the registries, and every (env, method) config resolved once."""
    import gymnasium

    import c2envs  # noqa: F401  (registers the C2 env ids)
    from c2algos.codesign import METHODS
    from c2bench.profiles import available_profiles, resolve_config

    unknown = [m for m in group.methods if m not in METHODS]
    if unknown:
        raise fail("methods", f"unknown method(s) {unknown}; registered: {sorted(METHODS)}")
    if group.profile not in available_profiles() and not Path(group.profile).is_file():
        raise fail(
            "profile",
            f"unknown profile {group.profile!r}; shipped: {list(available_profiles())} "
            "(or the path of a profile .toml)",
        )
    for env_id in group.envs:
        if ":" in env_id:  # Gymnasium's module:Id form: importing the module registers Id
            try:
                importlib.import_module(env_id.split(":", 1)[0])
            except ImportError as err:
                raise fail("envs", f"{env_id}: {err}") from None
    unknown = [e for e in group.envs if e.rsplit(":", 1)[-1] not in gymnasium.registry]
    if unknown:
        raise fail("envs", f"unregistered env id(s) {unknown}")
    for env_id in group.envs:
        for method in group.methods:
            try:
                resolve_config(
                    env_id,
                    method,
                    group.profile,
                    overrides=group.config_overrides(method),
                    env_kwargs=group.env_kwargs,
                )
            except ValueError as err:
                key = "method_overrides" if method in group.method_overrides else "overrides"
                raise fail(key, f"{env_id}/{method}: {err}") from None
