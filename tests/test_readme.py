"""The Python snippets of the README and of the documentation's hand-written pages run as
written (each fenced ``python`` block on its own, in a temporary working directory), so they
stay true: a broken example or a renamed API fails here.

The pages that ``docs/_ext/c2docs.py`` generates at build time (``docs/envs/``,
``docs/results/``, ``docs/_generated/``) are not read: they are made from the code itself."""

import re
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
