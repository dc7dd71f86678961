"""The documentation matches the code: every registered env has its page and its three
pictures, the generated tables come from the code, and the paper-fidelity page's stated
defaults are the code's defaults. (The snippets of the pages run in ``tests/test_readme.py``;
CI also builds the site with warnings as errors.)"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

import c2envs

DOCS = Path(__file__).resolve().parents[1] / "docs"
sys.path.insert(0, str(DOCS))
sys.path.insert(0, str(DOCS / "_ext"))

import c2docs  # noqa: E402
from render_envs import (  # noqa: E402
    DESIGNS,
    GROUNDS,
    HEIGHT,
    WIDTH,
    ground_image_path,
    image_path,
)

ALL_ENV_IDS = c2envs.ENV_IDS + c2envs.MIXED_ENV_IDS  # every env has its page


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_every_registered_env_has_its_three_pictures(env_id):
    frames = []
    for design in DESIGNS:
        path = image_path(env_id, design)
        assert path.is_file(), f"{path} is missing: run MUJOCO_GL=egl python docs/render_envs.py"
        image = Image.open(path)
        assert image.size == (WIDTH, HEIGHT)
        frames.append(np.asarray(image.convert("RGB"), dtype=np.int16))
    # Three different designs make three different pictures.
    for a, b in ((0, 1), (1, 2), (0, 2)):
        assert np.abs(frames[a] - frames[b]).mean() > 0.5


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_env_page_has_the_design_table_pictures_and_docstring(env_id):
    page = c2docs.env_page(env_id)
    env = gym.make(env_id)
    unwrapped = env.unwrapped
    env.close()
    assert page.startswith(f"# {env_id}\n")
    for design in DESIGNS:
        assert f"../images/envs/{env_id}_{design}.png" in page
    rows = [line for line in page.splitlines() if line.startswith("| ")]
    for index, name in enumerate(unwrapped.morph_names):
        low, high = unwrapped.morph_space.low[index], unwrapped.morph_space.high[index]
        assert any(
            row.startswith(f"| {index} | `{name}` | [{low:.4g}, {high:.4g}] |") for row in rows
        ), name
    for part in unwrapped.observation_structure:
        assert any(row.startswith(f"| `{part}` |") for row in rows), part
    # The class docstring follows, with Gymnasium's sections.
    assert "## Action Space" in page and "## Rewards" in page and "## Arguments" in page


def test_env_page_shows_what_each_parameter_scales_from_the_spec():
    page = c2docs.env_page("C2HalfCheetah-v0")
    assert (
        "| 0 | `back_thigh` | [0.5, 1.5] | 1 | 0.29 | capsules: `bthigh`; bodies: `bshin` |" in page
    )
    # Both mass models: the default design weighs the same, a longer one only under "density".
    mass_rows = {row.split(" | ")[0]: row for row in page.splitlines() if row.startswith("| ")}
    density, fixed = (float(x) for x in mass_rows["| default"].strip(" |").split(" | ")[1:])
    assert density == pytest.approx(fixed)
    density, fixed = (float(x) for x in mass_rows["| high"].strip(" |").split(" | ")[1:])
    assert density > fixed


def test_mixed_env_page_lists_each_choice_as_the_built_robot_applies_it():
    page = c2docs.env_page("C2HalfCheetahMixed-v0")
    assert (
        "| 6 | `back_thigh_motor` | [0, 2] | categorical | 0 (light), 1 (stock), 2 (strong) | 1 |"
        in page
    )
    assert "| 0 | `back_thigh` | [0.5, 1.5] | stepped | 0.5 to 1.5 in steps of 0.1 | 1 |" in page
    stock = gym.make("HalfCheetah-v5").unwrapped.model
    section = page[page.index("`back_thigh_motor` (index 6):") :]
    rows = [line for line in section.splitlines() if line.startswith("| `")][:3]
    # The stock gear (120) and thigh mass, times each catalogue choice's factors.
    for row, (name, gear, mass) in zip(
        rows, (("light", 0.6, 0.8), ("stock", 1.0, 1.0), ("strong", 1.5, 1.3)), strict=True
    ):
        assert row.startswith(f"| `{name}`")
        cells = row.strip(" |").split(" | ")
        assert float(cells[2]) == pytest.approx(gear * stock.actuator_gear[0, 0], rel=1e-3)
        assert float(cells[3]) == pytest.approx(mass * stock.body_mass[2], rel=1e-3)
    assert "The same at every choice: ctrlrange `bthigh` [-1, 1]." in section
    quadruped = c2docs.env_page("C2QuadrupedMixed-v0")
    assert "| `MG996R` | 2 | 1.08 | 7.5 |" in quadruped
    assert "| `MG90S` (default) | 1 | 0.22 | 10.5 |" in quadruped
    assert "## Catalogue" not in c2docs.env_page("C2HalfCheetah-v0")


def test_every_ground_picture_exists_and_the_slope_is_turned():
    for env_id, grounds in GROUNDS.items():
        for ground in grounds:
            image = Image.open(ground_image_path(env_id, ground))
            assert image.size == (WIDTH, HEIGHT)
    # The slope's picture turns the level frame: its horizon (grey sky above the floor) rises
    # to the right, so the sky reaches lower on the left.
    frame = np.asarray(
        Image.open(ground_image_path("C2HalfCheetah-v0", "slope")).convert("L"), dtype=float
    )
    sky = np.abs(np.diff(frame, axis=0)) > 40  # the first sharp edge from the top: the horizon
    first = np.where(sky.any(axis=0), np.argmax(sky, axis=0), HEIGHT)
    assert first[: WIDTH // 4].mean() > first[-WIDTH // 4 :].mean() + 20


def test_docstring_markdown_joins_wrapped_table_rows_and_converts_roles():
    doc = """
    | a | b |
    |---|---|
    | x | long text
    continued |
    See :class:`c2envs.cpg.CPG`.
    """
    text = c2docs.markdown_docstring(doc)
    assert "| x | long text continued |" in text
    assert "{py:class}`c2envs.cpg.CPG`" in text


def test_run_directory_table_lists_every_path_of_run_directory():
    from c2bench import RunDirectory

    table = c2docs.rundir_table()
    rows = [line for line in table.splitlines() if line.startswith("| `")]
    names = [row.split("`")[1] for row in rows]
    assert "designs.jsonl" in names and "summary.json" in names
    root = Path("RUN")
    for value in vars(RunDirectory(root)).values():
        if isinstance(value, Path) and value != root:
            path = value.relative_to(root).as_posix()
            assert any(
                n.rstrip("/") == path or n.startswith(path + "/") or path.startswith(n.rstrip("/"))
                for n in (name.replace("NNN", "").replace("*", "") for name in names)
            ), path


def test_simple_table_reads_rows_wider_than_their_border():
    lines = ["=====  ====", "a.txt  first", "wider_name.json  second", "   more", "=====  ===="]
    rows, after = c2docs._simple_table(lines)
    assert rows == [("a.txt", "first"), ("wider_name.json", "second more")]
    assert after == 5


def test_config_and_method_tables_come_from_the_registries():
    from c2algos.codesign import METHODS, RunConfig

    config = c2docs.config_table()
    defaults = RunConfig()
    assert f"| `episode_length` | `{defaults.episode_length!r}` |" in config
    assert f"| `beta_rule` | `{defaults.beta_rule!r}` |" in config
    methods = c2docs.methods_table()
    for name in METHODS:
        assert f"| `{name}` |" in methods


def test_results_pages_mirror_every_committed_leaderboard(tmp_path, monkeypatch):
    monkeypatch.setattr(c2docs, "RESULT_PAGES", tmp_path / "results")
    boards = c2docs.copy_results()
    committed = sorted(p.parent.name for p in c2docs.RESULTS.glob("*/LEADERBOARD.md"))
    assert boards == committed and "tenth" in boards
    index = (tmp_path / "results" / "index.md").read_text()
    for name in boards:
        assert f"{name}/LEADERBOARD" in index
        page = tmp_path / "results" / name / "LEADERBOARD.md"
        assert page.read_text().splitlines()[0].startswith("# Leaderboard")
        for plot in (c2docs.RESULTS / name / "plots").glob("*.png"):
            assert (page.parent / "plots" / plot.name).read_bytes() == plot.read_bytes()


FIDELITY = DOCS / "fidelity.md"
# A checked cell's settings: `key = value`, `TD3BC.key = value` or `ENV-ID.key = value`.
SETTING = re.compile(r"`([A-Za-z][\w.-]*) = ([^`]+)`")


def _table(text: str, header_start: str) -> tuple[list[str], list[list[str]]]:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    header = [cell.strip() for cell in lines[start].strip("|").split(" | ")]
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip().strip("|").split(" | ")])
    return header, rows


def _setting_value(name: str, settings: dict) -> object:
    """What the code says for a setting the fidelity page names (a RunConfig key under
    ``settings``, a c2algos class's constructor default, or an env's)."""
    import inspect

    import c2algos

    if "." not in name:
        assert name in settings, f"fidelity page names {name!r}, which is no RunConfig key"
        return settings[name]
    owner, key = name.rsplit(".", 1)
    if owner in gym.registry:
        env = gym.make(owner)
        try:
            if key == "morph_space":
                low, high = env.unwrapped.morph_space.low, env.unwrapped.morph_space.high
                assert len(set(low)) == 1 and len(set(high)) == 1, f"{owner}: bounds differ"
                return [float(low[0]), float(high[0])]
            cls = type(env.unwrapped)
        finally:
            env.close()
    else:
        cls = getattr(c2algos, owner)
    # The first class in the MRO whose constructor names the argument (others pass **kwargs on).
    for base in cls.__mro__:
        parameters = inspect.signature(base.__init__).parameters
        if key in parameters:
            return parameters[key].default
    raise AssertionError(f"{owner} has no argument {key!r}")


def fidelity_settings(text: str) -> dict[str, list[tuple[str, str, object]]]:
    """Column -> (row, name, stated value) of every checked setting of the page's table."""
    header, rows = _table(text, "| Setting |")
    checked = {"This project (default)": None, "`c2_official`": "c2_official"}
    found: dict[str, list[tuple[str, str, object]]] = {column: [] for column in checked}
    for row in rows:
        assert len(row) == len(header), f"row {row[0]!r} has {len(row)} cells, not {len(header)}"
        for column in checked:
            for name, value in SETTING.findall(row[header.index(column)]):
                found[column].append((row[0], name, ast.literal_eval(value)))
    return found


def _method_settings(method: str | None) -> dict:
    from c2algos.codesign import METHODS, RunConfig

    settings = RunConfig().to_dict()
    if method is not None:
        settings.update(getattr(METHODS[method], "settings", None) or {})
    return settings


def test_fidelity_page_states_the_codes_defaults():
    found = fidelity_settings(FIDELITY.read_text())
    methods = {"This project (default)": None, "`c2_official`": "c2_official"}
    names = set()
    for column, settings in found.items():
        values = _method_settings(methods[column])
        for row, name, stated in settings:
            actual = _setting_value(name, values)
            assert actual == stated, (
                f"{row!r}, {column}: the page says {name} = {stated!r}, the code {actual!r}"
            )
            names.add(name)
    # The settings issue 29 is about are on the page.
    for name in (
        "beta_rule",
        "q_normaliser",
        "policy_delay",
        "clear_ind_buffer",
        "grad_clamp",
        "alternate_random_designs",
        "C2HalfCheetah-v0.mass_model",
        "C2HalfCheetah-v0.morph_space",
    ):
        assert name in names, name


def test_fidelity_check_catches_a_wrong_default():
    text = FIDELITY.read_text().replace("`policy_delay = 1`", "`policy_delay = 3`", 1)
    found = fidelity_settings(text)
    wrong = [s for s in found["This project (default)"] if s[1] == "policy_delay"]
    assert wrong and wrong[0][2] == 3 != _setting_value("policy_delay", _method_settings(None))
    with pytest.raises(AssertionError, match="no RunConfig key"):
        _setting_value("no_such_key", _method_settings(None))


def test_fidelity_rules_named_on_the_page_are_registered():
    from c2algos import BETA_RULES

    for _, name, value in sum(fidelity_settings(FIDELITY.read_text()).values(), []):
        if name == "beta_rule":
            assert value in BETA_RULES
    for rule in re.findall(r'beta_rule = "(\w+)"', FIDELITY.read_text()):
        assert rule in BETA_RULES, rule


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_env_page_snippets_run(env_id):
    """The ``python`` blocks of an env's page (from its class docstring) run. They name two
    designs ``m1`` and ``m2`` without defining them: here the default and the upper bound."""
    blocks = re.findall(r"```python\n(.*?)```", c2docs.env_page(env_id), re.DOTALL)
    env = gym.make(env_id)
    m1, m2 = env.unwrapped.default_morph, env.unwrapped.morph_space.high
    env.close()
    for index, block in enumerate(blocks):
        namespace = {"gymnasium": gym, "m1": m1, "m2": m2}
        exec(compile(block, f"{env_id} page, python block {index}", "exec"), namespace)
        # A vector env in the example holds the two designs, one per sub-env.
        if "envs" in namespace and "obs" in namespace:
            width = len(m1)
            assert np.allclose(namespace["obs"][0, -width:], m1)
            assert np.allclose(namespace["obs"][1, -width:], m2)
            namespace["envs"].close()


def test_fidelity_page_names_existing_experiment_groups_and_methods():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    from c2algos.codesign import METHODS

    text = FIDELITY.read_text()
    experiments = Path(__file__).resolve().parents[1] / "benchmarks" / "experiments"
    groups = re.findall(r"`(\w+)\.toml` group `(\w+)`", text)
    assert len(groups) >= 5
    for name, group in groups:
        assert group in tomllib.loads((experiments / f"{name}.toml").read_text())["groups"]
    for method in ("c2", "c2_official", "c2_direct_copy", "coadapt_tb", "random"):
        assert f"`{method}`" in text and method in METHODS
