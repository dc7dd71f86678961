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


def _sections(doc: str) -> dict[str, str]:
    """A cleaned docstring's Markdown sections, ``"## Title"`` -> its text, in order (``""``:
    the text before the first; a fenced block's lines never start a section)."""
    sections: dict[str, list[str]] = {"": []}
    title, fenced = "", False
    for line in doc.splitlines():
        fenced ^= line.startswith("```")
        if line.startswith("## ") and not fenced:
            title = line
            sections[title] = []
        sections[title].append(line)
    return {t: "\n".join(lines) for t, lines in sections.items() if t or any(lines)}


def class_docstring(env_cls: type) -> str:
    """An env class's docstring whose missing sections come from the nearest base class with
    a sectioned docstring, in that class's order and marked as its: a variant (the mixed-space
    envs of :mod:`c2envs.mixed`) documents only what it changes."""
    doc = inspect.cleandoc(env_cls.__doc__ or "")
    base = next(
        (
            b
            for b in env_cls.__mro__[1:]
            if b.__module__.startswith("c2envs.")
            and len(_sections(inspect.cleandoc(b.__doc__ or ""))) > 1
        ),
        None,
    )
    if base is None:
        return doc
    own = _sections(doc)
    note = f"*As in :class:`{base.__module__}.{base.__name__}`:*\n\n"
    merged = {"": own[""]} if "" in own else {}
    for title, text in _sections(inspect.cleandoc(base.__doc__ or "")).items():
        if title:
            merged[title] = own.get(title, text.replace("\n", f"\n{note}", 1))
    merged.update({t: text for t, text in own.items() if t not in merged})
    return "\n\n".join(text.strip("\n") for text in merged.values())


def _describe_entry(entry: dict[str, Any]) -> str:
    parts = []
    for key, items in entry.items():
        if key in ("bounds", "tie", "step", "choices", "default"):
            continue  # the design table's bounds and values, the catalogue section's choices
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


def _applied(unwrapped: Any) -> dict[str, str]:
    """What the built robot's design sets, by name: each actuator's gear and control range
    and each body's mass (MuJoCo), or the servos' torque and speed (the PyBullet quadruped);
    and the total mass."""
    model = getattr(unwrapped, "model", None)
    if model is None:
        dims = unwrapped.dimensions
        return {
            "servo torque (N m)": _number(dims.servo_torque),
            "servo speed (rad/s)": _number(dims.servo_speed),
            "body mass (kg)": _number(dims.body_mass),
            "total mass (kg)": _number(dims.total_mass),
        }
    import mujoco

    out = {}
    for a in range(model.nu):
        name = _code(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a))
        low, high = model.actuator_ctrlrange[a]
        out[f"gear {name}"] = _number(model.actuator_gear[a, 0])
        out[f"ctrlrange {name}"] = f"[{_number(low)}, {_number(high)}]"
    for b in range(1, model.nbody):
        name = _code(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b))
        out[f"mass {name} (kg)"] = _number(model.body_mass[b])
    out["total mass (kg)"] = _number(model.body_mass.sum())
    return out


def catalogue_section(env_id: str) -> list[str]:
    """The ``Catalogue`` section of a mixed-space env's page: for each categorical design
    variable, what each of its choices sets on the built robot (the stock design otherwise),
    measured from the env; empty for an env without categorical variables."""
    import gymnasium as gym

    env = gym.make(env_id)
    unwrapped = env.unwrapped
    variables = getattr(unwrapped.morph_space, "variables", ())
    categorical = [(i, v) for i, v in enumerate(variables) if v.kind == "categorical"]
    if not categorical:
        env.close()
        return []
    lines = [
        "",
        "## Catalogue (generated)",
        "",
        "What each choice sets on the built robot, every other variable at its default "
        "(measured from the env; only the numbers some choice changes, then what stays):",
    ]
    try:
        for i, var in categorical:
            applied = []
            for index in range(len(var.choices)):
                morph = unwrapped.default_morph.copy()
                morph[i] = index
                env.reset(seed=0, options={"morph": morph})
                applied.append(_applied(unwrapped))
            changed = [k for k in applied[0] if len({a[k] for a in applied}) > 1]
            lines += ["", f"`{var.name}` (index {i}):", ""]
            lines += ["| choice | index | " + " | ".join(changed) + " |"]
            lines += ["|---|---|" + "---|" * len(changed)]
            for index, (name, values) in enumerate(zip(var.choices, applied, strict=True)):
                default = " (default)" if index == var.default else ""
                cells = " | ".join(values[k] for k in changed)
                lines.append(f"| {_code(name)}{default} | {index} | {cells} |")
            driven = {k.split(" ", 1)[1] for k in changed if k.startswith("gear ")}
            kept = [f"{k} {applied[0][k]}" for k in applied[0] if k.startswith("ctrlrange ")]
            kept = [k for k in kept if k.split(" ")[1] in driven]
            if kept:
                lines += ["", "The same at every choice: " + ", ".join(kept) + "."]
    finally:
        env.close()
    return lines


def env_page(env_id: str) -> str:
    """The Markdown page of one registered env."""
    import gymnasium as gym

    spec = gym.spec(env_id)
    env = gym.make(env_id)
    unwrapped = env.unwrapped
    env_cls = type(unwrapped)
    names = list(unwrapped.morph_names)
    low, high = unwrapped.morph_space.low, unwrapped.morph_space.high
    variables = getattr(unwrapped.morph_space, "variables", None)  # a MixedBox's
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
    if variables:
        captions["low"] = "every variable at its lowest value (the first catalogue choice)"
        captions["high"] = "every variable at its highest value (the last catalogue choice)"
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
        "| Num | Name | Bounds | "
        + ("Kind | Allowed values | " if variables else "")
        + "Default | Stock size (m) | Scales (morph spec) |",
        "|---|---|---|" + ("---|---|" if variables else "") + "---|---|---|",
    ]
    for i, name in enumerate(names):
        size = _number(sizes[name]) if name in sizes else "-"
        what = scales.get(name, "see Design Parameters below")
        kind = f"{variables[i].kind} | {variables[i].allowed_text()} | " if variables else ""
        lines.append(
            f"| {i} | {_code(name)} | [{_number(low[i])}, {_number(high[i])}] | {kind}"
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
    lines += catalogue_section(env_id)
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
    body = markdown_docstring(class_docstring(env_cls))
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

    env_ids = c2envs.ENV_IDS + c2envs.MIXED_ENV_IDS
    for stale in set(ENV_PAGES.glob("*.md")) - {ENV_PAGES / f"{i}.md" for i in env_ids}:
        stale.unlink()
    for env_id in env_ids:
        write_if_changed(ENV_PAGES / f"{env_id}.md", env_page(env_id))
    write_if_changed(GENERATED / "envs_table.md", envs_index(env_ids))
    write_if_changed(GENERATED / "config.md", config_table())
    write_if_changed(GENERATED / "methods.md", methods_table())
    write_if_changed(GENERATED / "records.md", records_table())
    write_if_changed(GENERATED / "rundir.md", rundir_table(app))
    copy_results()


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
