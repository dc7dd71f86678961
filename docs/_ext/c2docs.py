"""Sphinx extension: the pages that are generated from the code and the committed results.

At ``builder-inited`` it writes (none of it committed; see ``.gitignore``):

* ``envs/<env id>.md``: one page per registered env, from the env itself (its design space,
  stock sizes and masses from ``export_design``, observation layout, action space, registration
  and constructor signature) and its class docstring (Gymnasium's Markdown sections), with the
  three pictures of ``docs/render_envs.py``;
* ``_generated/envs_table.md``: the table of registered envs (``environments.md`` includes it);
* ``_generated/config.md``: every :class:`~c2algos.codesign.RunConfig` field with its default and range;
* ``_generated/methods.md``: the method registry :data:`~c2algos.codesign.METHODS`;
* ``_generated/records.md``: every field of the records a run writes
  (:mod:`c2algos.codesign.records`), one table per record;
* ``results/``: a copy of ``benchmarks/results``' README, leaderboards and plots.

An env or config page is rewritten only when its text changes, so incremental builds stay
incremental; the results are copied afresh, so a deleted run leaves nothing behind.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import shutil
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
ENV_PAGES = DOCS / "envs"
RESULT_PAGES = DOCS / "results"
RESULTS = ROOT / "benchmarks" / "results"
sys.path.insert(0, str(DOCS))

from render_envs import DESIGNS, image_path  # noqa: E402

# An RST role in a Markdown docstring (":class:`c2envs.cpg.CPG`") and its MyST spelling.
_ROLE = re.compile(r":(class|func|data|meth|mod|attr|obj):`([^`]+)`")


def write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def _code(value: Any) -> str:
    return f"`{value}`"


def _number(value: float) -> str:
    return f"{value:.4g}"


def markdown_docstring(doc: str) -> str:
    """An env class docstring as MyST Markdown: RST roles become MyST roles, and a table row
    that a docstring wraps over several lines (it does not end with ``|``) is joined."""
    lines = inspect.cleandoc(doc).splitlines()
    out: list[str] = []
    for line in lines:
        previous = out[-1] if out else ""
        in_row = previous.startswith("|") and not previous.rstrip().endswith("|")
        if in_row and line.strip():
            out[-1] = f"{previous.rstrip()} {line.strip()}"
        else:
            out.append(line)
    return _ROLE.sub(lambda m: f"{{py:{m.group(1)}}}`{m.group(2)}`", "\n".join(out)) + "\n"


def _describe_entry(entry: dict[str, Any]) -> str:
    parts = []
    for key, items in entry.items():
        if key in ("bounds", "tie"):
            continue
        names = []
        for item in items:
            if isinstance(item, dict):
                names.append(", ".join(f"{k}={v}" for k, v in item.items()))
            else:
                names.append(str(item))
        parts.append(f"{key}: " + ", ".join(_code(n) for n in names))
    return "; ".join(parts)


def _scales(env_cls: type) -> dict[str, str]:
    """Design parameter -> what it scales, from the env's morph spec (ties included)."""
    spec = getattr(env_cls, "morph_spec", None)
    if spec is None:
        return {}
    entries = spec.to_dict()
    scales = {name: _describe_entry(entry) for name, entry in entries.items() if "tie" not in entry}
    for name, entry in entries.items():
        if "tie" in entry:
            scales[entry["tie"]] += f"; tied entry {_code(name)}: {_describe_entry(entry)}"
    return scales


def _export(env_id: str, morph: Any, **kwargs: Any) -> dict[str, Any]:
    import gymnasium as gym

    env = gym.make(env_id, morph=morph, **kwargs)
    try:
        suffix = getattr(env.unwrapped, "design_file_suffix", ".xml")
        with tempfile.TemporaryDirectory() as tmp:
            return env.unwrapped.export_design(Path(tmp) / f"design{suffix}")
    finally:
        env.close()


def env_page(env_id: str) -> str:
    """The Markdown page of one registered env."""
    import gymnasium as gym

    spec = gym.spec(env_id)
    env = gym.make(env_id)
    unwrapped = env.unwrapped
    env_cls = type(unwrapped)
    names = list(unwrapped.morph_names)
    low, high = unwrapped.morph_space.low, unwrapped.morph_space.high
    default = unwrapped.default_morph
    structure = dict(unwrapped.observation_structure)
    observation_space, action_space = env.observation_space, env.action_space
    env.close()

    designs = {label: make(unwrapped) for label, make in DESIGNS.items()}
    mass_models = ("density", "fixed_total") if hasattr(unwrapped, "mass_model") else (None,)
    exports = {
        (label, model): _export(env_id, morph, **({} if model is None else {"mass_model": model}))
        for label, morph in designs.items()
        for model in mass_models
    }
    stock = exports[("default", mass_models[0])]
    sizes = stock.get("segment_length_m") or stock.get("dimensions_m") or {}
    scales = _scales(env_cls)

    lines = [
        f"# {env_id}",
        "",
        f"`gymnasium.make({env_id!r})` builds {_code(env_cls.__module__ + '.' + env_cls.__name__)},",
        f"registered with `max_episode_steps={spec.max_episode_steps}`. Everything above the line",
        "is generated from the env itself when the docs are built; below it is the class docstring.",
        "",
    ]
    captions = {
        "low": "every factor at its lower bound",
        "default": "the default (stock) design",
        "high": "every factor at its upper bound",
    }
    for label in DESIGNS:
        rel = Path("..", image_path(env_id, label).relative_to(DOCS)).as_posix()
        lines.append(f"![{env_id}, {captions[label]}]({rel})")
    lines += [
        "",
        f"*Left to right: {', '.join(captions.values())}; the first frame after "
        "`reset(seed=0)` (`docs/render_envs.py`).*",
        "",
        "## Design space (generated)",
        "",
        "| Num | Name | Bounds | Default | Stock size (m) | Scales (morph spec) |",
        "|---|---|---|---|---|---|",
    ]
    for i, name in enumerate(names):
        size = _number(sizes[name]) if name in sizes else "-"
        what = scales.get(name, "see Design Parameters below")
        lines.append(
            f"| {i} | {_code(name)} | [{_number(low[i])}, {_number(high[i])}] | "
            f"{_number(default[i])} | {size} | {what} |"
        )
    lines += ["", "Total mass (kg) of the pictured designs"]
    if mass_models[0] is None:
        lines[-1] += " (the env's own mass model, see the docstring):"
        lines += ["", "| design | total mass (kg) |", "|---|---|"]
        for label in DESIGNS:
            lines.append(f"| {label} | {_number(exports[(label, None)]['total_mass_kg'])} |")
    else:
        lines[-1] += " under each `mass_model`:"
        lines += ["", "| design | " + " | ".join(f"`{m}`" for m in mass_models) + " |"]
        lines += ["|---|" + "---|" * len(mass_models)]
        for label in DESIGNS:
            masses = [_number(exports[(label, m)]["total_mass_kg"]) for m in mass_models]
            lines.append(f"| {label} | " + " | ".join(masses) + " |")
    lines += [
        "",
        "## Spaces (generated)",
        "",
        f"- Action space: `{action_space}`",
        f"- Observation space: a `Box` of shape `{observation_space.shape}`, "
        f"`{observation_space.dtype}`; its parts in order (`observation_structure`):",
        "",
        "| Part | Slice | Length | Bounds |",
        "|---|---|---|---|",
    ]
    start = 0
    for part, length in structure.items():
        part_low = observation_space.low[start : start + length].min()
        part_high = observation_space.high[start : start + length].max()
        lines.append(
            f"| {_code(part)} | {start}:{start + length} | {length} | "
            f"[{_number(part_low)}, {_number(part_high)}] |"
        )
        start += length
    signature = str(inspect.signature(env_cls.__init__)).replace("(self, ", "(", 1)
    lines += [
        "",
        "Constructor (keyword arguments of `gymnasium.make`):",
        "",
        "```text",
        f"{env_cls.__name__}{signature}",
        "```",
        "",
        "---",
        "",
    ]
    body = markdown_docstring(env_cls.__doc__ or "")
    return "\n".join(lines) + "\n" + body


def envs_index(env_ids: tuple[str, ...]) -> str:
    import gymnasium as gym

    lines = [
        "| Env | Design parameters | Observation (`observation_structure`) | Action |",
        "|---|---|---|---|",
    ]
    for env_id in env_ids:
        env = gym.make(env_id)
        u = env.unwrapped
        names = ", ".join(_code(n) for n in u.morph_names)
        layout = ", ".join(f"{_code(k)} {v}" for k, v in u.observation_structure.items())
        lines.append(
            f"| [{env_id}](envs/{env_id}.md) | {names} | {layout}: "
            f"{env.observation_space.shape[0]} | {env.action_space.shape[0]} |"
        )
        env.close()
    return "\n".join(lines) + "\n"


def config_table() -> str:
    """Every RunConfig field: name, default, allowed values, its one-line doc and, for a key
    added after runs were saved, what those runs did (``RunConfig.from_saved``)."""
    from c2algos.codesign.config import RunConfig, _allowed

    lines = [
        "| Key | Default | Allowed | Meaning | A saved config without the key ran with |",
        "|---|---|---|---|---|",
    ]
    for f in dataclasses.fields(RunConfig):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        allowed = _allowed(f).removeprefix("; ")
        doc = f.metadata["doc"].replace("|", "\\|")
        legacy = f.metadata.get("legacy", dataclasses.MISSING)
        legacy = "" if legacy is dataclasses.MISSING else f"`{legacy!r}`"
        lines.append(f"| `{f.name}` | `{default!r}` | {allowed} | {doc} | {legacy} |")
    return "\n".join(lines) + "\n"


def records_table() -> str:
    """One table per record of :mod:`c2algos.codesign.records`: each row key in its order, its
    type, whether every row has it, and its doc."""
    from c2algos.codesign import records

    presence = {
        "required": "every row",
        "nullable": "every row (null: no value)",
        "optional": "where it has a value (older rows may lack it)",
    }
    out = []
    for kind in (
        records.EpisodeRecord,
        records.DesignRecord,
        records.ProbeRecord,
        records.ProbeDesign,
        records.SummaryRecord,
    ):
        doc = inspect.getdoc(kind).splitlines()[0]
        out += [f"**`{kind.__name__}`** ({doc})", "", "| Key | Type | In | Meaning |"]
        out.append("|---|---|---|---|")
        for f in dataclasses.fields(kind):
            m = f.metadata
            meaning = m["doc"].replace("|", "\\|")
            key = m["key"] or f.name
            out.append(
                f"| `{key}` | {m['kind'].__name__} | {presence[m['presence']]} | {meaning} |"
            )
        out.append("")
    return "\n".join(out)


def methods_table() -> str:
    from c2algos.codesign import METHODS

    fields = [f.name for f in dataclasses.fields(next(iter(METHODS.values())))]
    lines = ["| " + " | ".join(fields) + " |", "|" + "---|" * len(fields)]
    for spec in METHODS.values():
        cells = []
        for name in fields:
            value = getattr(spec, name)
            if isinstance(value, Mapping):
                value = ", ".join(f"{k} = {v!r}" for k, v in value.items())
            if value in (None, ""):
                cells.append("-")
            else:
                cells.append(str(value) if name == "description" else f"`{value}`")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _simple_table(lines: list[str]) -> tuple[list[tuple[str, str]], int]:
    """The rows of the first RST simple table of two columns in ``lines`` and the index of
    the line after it. Columns are split at the first run of two or more spaces, so a name
    wider than its border (docutils would call the table malformed) still reads; a line that
    starts with spaces continues the row above."""
    borders = [i for i, line in enumerate(lines) if re.fullmatch(r"=+ +=+", line.strip())]
    if len(borders) < 2:
        raise ValueError("no simple table (two '=== ===' border lines) found")
    rows: list[tuple[str, str]] = []
    for line in lines[borders[0] + 1 : borders[1]]:
        if line.startswith(" ") and rows:
            rows[-1] = (rows[-1][0], f"{rows[-1][1]} {line.strip()}")
        elif line.strip():
            name, *text = re.split(r"\s{2,}", line.strip(), maxsplit=1)
            rows.append((name, " ".join(text)))
    return rows, borders[1] + 1


def _rst_inline(text: str) -> str:
    """RST inline markup of a docstring as MyST: ``code`` and roles."""
    text = _ROLE.sub(lambda m: f"{{py:{m.group(1)}}}`{m.group(2)}`", text)
    return re.sub(r"``([^`]+)``", r"`\1`", text)


def rundir_table(app: Any = None) -> str:
    """The run directory's file table from ``c2bench.rundir``'s docstring, checked against
    the paths a :class:`~c2bench.RunDirectory` names: a path missing from the table is a
    build warning (an error under ``-W``)."""
    import fnmatch

    import c2bench.rundir as rundir

    lines = inspect.cleandoc(rundir.__doc__ or "").splitlines()
    rows, after = _simple_table(lines)
    names = [name.strip("`") for name, _ in rows]
    patterns = [re.sub(r"NNN|K|\*", "*", n).rstrip("/") for n in names]
    root = Path("RUN")
    owned = {
        value.relative_to(root).as_posix()
        for value in vars(rundir.RunDirectory(root)).values()
        if isinstance(value, Path) and value != root
    }
    missing = sorted(
        path
        for path in owned
        if not any(
            fnmatch.fnmatch(path, p) or p.startswith(path + "/") or path.startswith(p + "/")
            for p in patterns
        )
    )
    if missing and app is not None:
        from sphinx.util import logging

        logging.getLogger(__name__).warning(
            "c2bench.rundir's file table lacks %s, which RunDirectory names", missing
        )
    out = ["| File | What |", "|---|---|"]
    out += [
        f"| `{n}` | {_rst_inline(text).replace('|', chr(92) + '|')} |"
        for n, (_, text) in zip(names, rows, strict=True)
    ]
    rest = "\n".join(lines[after:]).strip()
    return "\n".join(out) + "\n\n" + _rst_inline(rest) + "\n"


def _rewrite_links(text: str, known: set[str]) -> str:
    """Relative links to files that are not pages of the results become plain code, since
    they point into the repository (experiment files, scripts), not into the docs."""

    def fix(match: re.Match[str]) -> str:
        label, target = match.group(1), match.group(2)
        if target.startswith(("http://", "https://", "#")) or target in known:
            return match.group(0)
        return label if label.startswith("`") else f"`{label}`"

    return re.sub(r"(?<!!)\[([^\]]+)\]\(([^)\s]+)\)", fix, text)


def copy_results() -> list[str]:
    """Mirror benchmarks/results' README, leaderboards and plots; return the leaderboards."""
    out = RESULT_PAGES
    shutil.rmtree(out, ignore_errors=True)  # a deleted result leaves no page behind
    boards = sorted(p.parent.name for p in RESULTS.glob("*/LEADERBOARD.md"))
    known = {f"{name}/LEADERBOARD.md" for name in boards}
    for name in boards:
        board = RESULTS / name / "LEADERBOARD.md"
        write_if_changed(out / name / "LEADERBOARD.md", _rewrite_links(board.read_text(), set()))
        for plot in sorted((RESULTS / name).glob("plots/*.png")):
            (out / name / "plots").mkdir(parents=True, exist_ok=True)
            shutil.copy2(plot, out / name / "plots" / plot.name)
    readme = _rewrite_links((RESULTS / "README.md").read_text(), known)
    toctree = "\n".join(
        ["", "```{toctree}", ":hidden:", "", *(f"{n}/LEADERBOARD" for n in boards), "```", ""]
    )
    write_if_changed(out / "index.md", readme + toctree)
    return boards


def generate(app: Any = None) -> None:
    import c2envs

    for stale in set(ENV_PAGES.glob("*.md")) - {ENV_PAGES / f"{i}.md" for i in c2envs.ENV_IDS}:
        stale.unlink()
    for env_id in c2envs.ENV_IDS:
        write_if_changed(ENV_PAGES / f"{env_id}.md", env_page(env_id))
    write_if_changed(GENERATED / "envs_table.md", envs_index(c2envs.ENV_IDS))
    write_if_changed(GENERATED / "config.md", config_table())
    write_if_changed(GENERATED / "methods.md", methods_table())
    write_if_changed(GENERATED / "records.md", records_table())
    write_if_changed(GENERATED / "rundir.md", rundir_table(app))
    copy_results()


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
