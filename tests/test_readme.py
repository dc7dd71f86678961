"""The Python snippets of the README and of the documentation's hand-written pages run as
written (each fenced ``python`` block on its own, in a temporary working directory), so they
stay true: a broken example or a renamed API fails here.

The pages that ``docs/_ext/c2docs.py`` generates at build time (``docs/envs/``,
``docs/results/``, ``docs/_generated/``) are not read: they are made from the code itself."""

import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ("docs/_build", "docs/_generated", "docs/envs", "docs/results")
PAGES = [ROOT / "README.md"] + sorted(
    path
    for path in (ROOT / "docs").rglob("*.md")
    if not path.relative_to(ROOT).as_posix().startswith(GENERATED)
)
BLOCKS = [
    (path.relative_to(ROOT).as_posix(), index, block)
    for path in PAGES
    for index, block in enumerate(re.findall(r"```python\n(.*?)```", path.read_text(), re.DOTALL))
]


def test_the_readme_and_the_docs_have_snippets():
    pages = {page for page, _, _ in BLOCKS}
    assert "README.md" in pages and len(pages) >= 4
    assert len(BLOCKS) >= 6


@pytest.mark.parametrize(
    "page, index, block", BLOCKS, ids=[f"{page}:{index}" for page, index, _ in BLOCKS]
)
def test_snippet_runs(page, index, block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(block, f"{page} python block {index}", "exec"), {"__name__": "docs_snippet"})


def test_the_readme_set_up_is_cis_and_names_every_extra():
    """The README's first command installs as ``.ci/run`` does (torch pinned first, then the
    project with ``[dev]``), says how to choose torch's CPU or CUDA build, and names every
    extra of pyproject.toml."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    readme = (ROOT / "README.md").read_text()
    first = next(line for line in readme.splitlines() if line.startswith("python3 -m venv"))
    ci = (ROOT / ".ci" / "run").read_text()
    pins = re.findall(r"pip install (?:-q )?(torch==[\d.]+)", ci)
    assert pins and f'pip install {pins[0]} && pip install -e ".[dev]"' in first
    assert "CPU build" in readme and "CUDA build" in readme
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    named = readme[readme.index("Extras (") :].split("\n\n")[0]
    for extra in extras:
        assert f"`{extra}`" in named, extra
    assert not any("moviepy" in req for req in extras["video"])  # c2bench.video needs imageio


# ----------------------------------------------------------------------------- shell blocks
# The shell blocks of the README and of the hand-written pages this test keeps (the
# leaderboard and performance guides are checked by their own tests' owners: not here).
SHELL_PAGES = ["README.md", "docs/quickstart.md", "docs/environments.md"] + [
    f"docs/guides/{name}.md"
    for name in ("algorithms", "own_robot", "codesign", "reliability", "development")
]
# A command's comment that says how long it takes.
TAKES = re.compile(r"\d+(\.\d+)?(-\d+)? ?(s|min|minutes|hours?|run-hours)\b|minutes|hours")
SETUP = 'python3 -m venv .venv && . .venv/bin/activate && pip install torch==2.13.0 && pip install -e ".[dev]"'
MAIN_JOB = "c2 run --env C2HalfCheetah-v0 --method c2 --profile smoke --seed 0"
# The commands that are short and run in the tests, each with the test that runs it (the
# tests run them on a tiny run of their own, not on the block's minutes-long one); the others
# must say how long they take, in their own comment or in the block's first line.
RUN_BY_TESTS = {
    "c2 eval runs/ant --design best --video best.mp4": "tests/test_ecosystem.py::"
    "test_c2_eval_reproduces_the_recorded_returns_and_writes_a_video",
    "c2 eval runs/hc-c2-0 --design best --video best.mp4": "tests/test_ecosystem.py::"
    "test_c2_eval_reproduces_the_recorded_returns_and_writes_a_video",
    "c2 export-dataset runs/hc-c2-0 datasets/": "tests/test_ecosystem.py::"
    "test_export_dataset_to_a_relative_folder",
    "optuna-dashboard runs/hc-c2-0/optuna.journal": "tests/test_ecosystem.py::"
    "test_optuna_dashboard_lists_the_history",
    "c2 bench report results/tenth": "tests/test_report.py::test_report_files_and_plots",
    "c2 run ... --resume": "tests/test_reliability.py::"
    "test_sigint_checkpoints_and_prints_how_to_resume",
    "c2 run --help": "tests/test_readme.py::test_c2_run_help_lists_every_config_key",
    "python docs/check_render.py docs/_build/html --screenshot docs/_build/env-page.png": "tests/"
    "test_docs_render.py::test_headless_chromium_draws_the_env_page_with_its_math",
    "python -m pytest tests/test_mujoco_envs.py -q": "tests/test_mujoco_envs.py",
    "python -m pytest "
    '"tests/test_reliability.py::test_sigint_checkpoints_and_prints_how_to_resume"': "tests/"
    "test_reliability.py::test_sigint_checkpoints_and_prints_how_to_resume",
    "ruff check . && ruff format --check .": ".ci/run",
    # The set-up as .ci/run makes it (test_the_readme_set_up_is_cis_and_names_every_extra),
    # then the main job, which the test below runs as written.
    SETUP + " && " + MAIN_JOB: "tests/test_readme.py::test_the_main_job_runs_as_written",
    ". .venv/bin/activate && python -m pytest -n 2 -q": ".ci/run",
    "python -m pytest -n 2 -q": ".ci/run",
    "pip install torch==2.13.0": ".ci/run",
    'pip install -e ".[dev]"': ".ci/run",
    'pip install -e ".[docs]"': ".ci/run",
    "python -m sphinx -W -b html docs docs/_build/html": ".ci/run",
    "python -m pytest -k quadruped -q": "tests/test_quadruped.py",
}


def shell_commands(page: str) -> list[tuple[str, str, str]]:
    """(command, its comment, the block's first comment) of each line of the page's bash
    blocks, with ``\\`` continuations joined."""
    found = []
    for block in re.findall(r"```bash\n(.*?)```", (ROOT / page).read_text(), re.DOTALL):
        text = block.replace("\\\n", " ")
        lines = [line for line in text.splitlines() if line.strip()]
        heading = lines[0] if lines[0].startswith("#") else ""
        for line in lines:
            if line.startswith("#"):
                continue
            command, _, comment = line.partition("  #")
            found.append((" ".join(command.split()), comment.strip(), heading))
    return found


def test_every_shell_command_is_run_by_a_test_or_says_how_long_it_takes():
    """What the issue's fresh-machine check asks: a command runs as written in a test, or its
    block says that it takes minutes or hours."""
    unchecked = []
    for page in SHELL_PAGES:
        for command, comment, heading in shell_commands(page):
            if command in RUN_BY_TESTS:
                where = RUN_BY_TESTS[command]
                path, _, name = where.partition("::")
                assert (ROOT / path).exists(), where
                assert not name or f"def {name}(" in (ROOT / path).read_text(), where
            elif not (TAKES.search(comment) or TAKES.search(heading)):
                unchecked.append(f"{page}: {command}")
    assert unchecked == []


def test_the_command_check_reads_continuations_and_comments(tmp_path, monkeypatch):
    page = tmp_path / "page.md"
    page.write_text(
        "```bash\n# set-up: minutes\nc2 run --env X \\\n  --seed 0  # 3 s\nc2 bare\n```\n"
    )
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert shell_commands("page.md") == [
        ("c2 run --env X --seed 0", "3 s", "# set-up: minutes"),
        ("c2 bare", "", "# set-up: minutes"),
    ]
    assert TAKES.search("58 run-hours") and TAKES.search("about 4-5 min") and not TAKES.search("x")


def test_c2_run_help_lists_every_config_key(capsys):
    from c2algos.codesign.config import field_docs
    from c2bench.cli import main as c2_main
    from c2bench.profiles import IDENTITY_KEYS

    with pytest.raises(SystemExit) as exit_info:
        c2_main(["run", "--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    for key in field_docs():
        if key not in IDENTITY_KEYS:  # flags of their own (--env, --seed, --env-kwargs, ...)
            assert f"  {key} " in out, key


def test_the_main_job_runs_as_written(tmp_path, monkeypatch, capsys):
    """The README's main job (the smoke profile, about 20 s), in a fresh working folder: it
    names its new run directory and ends with the best design and where its files are."""
    import shlex

    from c2bench.cli import main as c2_main

    monkeypatch.chdir(tmp_path)
    argv = shlex.split(MAIN_JOB)
    assert c2_main(argv[1:] + ["--no-progress"]) == 0
    captured = capsys.readouterr()
    run = tmp_path / "runs" / "C2HalfCheetah-v0-c2-seed0-1"
    assert "runs/C2HalfCheetah-v0-c2-seed0-1" in captured.err
    assert (run / "summary.json").is_file() and (run / "best_design.xml").is_file()
    assert "best" in captured.out


def test_the_own_robot_toml_block_is_the_python_blocks_spec():
    """The own-robot guide's ``toml`` block is "the same spec as TOML": it reads
    (``MorphSpec.from_toml``) as the spec its ``python`` block registers."""
    import ast

    from c2envs import MorphSpec

    page = (ROOT / "docs" / "guides" / "own_robot.md").read_text()
    (toml,) = re.findall(r"```toml\n(.*?)```", page, re.DOTALL)
    python = next(b for b in re.findall(r"```python\n(.*?)```", page, re.DOTALL) if "SPEC = {" in b)
    tree = ast.parse(python)
    spec = next(
        ast.literal_eval(node.value)
        for node in tree.body
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "SPEC"
    )
    assert MorphSpec.from_toml(toml) == MorphSpec.from_dict(spec)
