"""Rough edges a new user hit (issue 49, item 9): an empty report, a missing profile file,
math that needs the network, untracked outputs, a legend over the data, machine paths."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from c2bench.cli import main as c2_main
from c2bench.leaderboard import cli as bench_cli
from c2bench.leaderboard.experiment import EXPERIMENT_JSON
from c2bench.profiles import load_profile

ROOT = Path(__file__).resolve().parents[1]


def test_report_of_a_folder_without_runs_says_so_and_writes_nothing(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert bench_cli.main(["bench", "report", str(empty)]) == 2
    assert f"no runs under {empty}" in capsys.readouterr().err
    (empty / EXPERIMENT_JSON).write_text("{}")  # a sweep that has started no run yet
    (empty / "runs").mkdir()
    assert bench_cli.main(["bench", "report", str(empty)]) == 2
    assert "nothing written" in capsys.readouterr().err
    assert sorted(p.name for p in empty.iterdir()) == [EXPERIMENT_JSON, "runs"]


def test_a_missing_profile_file_is_named_as_a_missing_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=r"profile file 'myprofile.toml' does not exist"):
        load_profile("myprofile.toml")
    with pytest.raises(ValueError, match=r"profile file 'conf/p' does not exist"):
        load_profile("conf/p")
    (tmp_path / "folder.toml").mkdir()
    with pytest.raises(ValueError, match=r"profile file 'folder.toml' is not a file"):
        load_profile("folder.toml")
    with pytest.raises(ValueError, match=r"unknown profile 'huge': choose one of"):
        load_profile("huge")  # a name, not a path: the shipped profiles
    argv = ["run", "--env", "C2HalfCheetah-v0", "--profile", "missing.toml", "--out", "r"]
    assert c2_main(argv) == 2
    err = capsys.readouterr().err
    assert "profile file 'missing.toml' does not exist" in err and "smoke" in err
    assert not (tmp_path / "r").exists()


@pytest.mark.skipif(shutil.which("git") is None, reason="no git")
def test_the_outputs_of_the_documented_commands_are_ignored_in_the_repo_root():
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    paths = ["results/tenth/LEADERBOARD.md", "datasets/c2/x", "best.mp4", "runs/a/config.json"]
    done = subprocess.run(
        ["git", "check-ignore", "--no-index", *paths], cwd=ROOT, capture_output=True, text=True
    )
    assert done.stdout.split() == paths
    # Only in the root: the package's and the committed results' files stay tracked.
    kept = ["benchmarks/results/README.md", "c2bench/profiles/smoke.toml", "docs/a.mp4"]
    done = subprocess.run(
        ["git", "check-ignore", "--no-index", *kept], cwd=ROOT, capture_output=True, text=True
    )
    assert done.stdout == ""


def test_the_eval_return_legend_hides_no_point():
    from c2bench.run_plots import designs_figure

    # The last point lowest and rightmost: where a "lower right" legend inside the axes sat.
    returns = [-10.0, -5.0, 0.0, 3.0, -40.0]
    records = [
        {
            "iteration": i,
            "eval_return": r,
            "source": "initial" if i < 2 else "optimized",
            "surrogate": None if i < 2 else 0.1 * i,
        }
        for i, r in enumerate(returns)
    ]
    fig = designs_figure(records)
    fig.canvas.draw()
    legends = fig.legends + [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    assert legends
    ax = fig.axes[0]
    points = ax.transData.transform([(i, r) for i, r in enumerate(returns)])
    for legend in legends:
        box = legend.get_window_extent()
        assert not any(box.contains(x, y) for x, y in points)
        assert not box.overlaps(ax.get_window_extent())  # outside the axes altogether
    texts = [t.get_text() for legend in legends for t in legend.get_texts()]
    assert {"eval return", "initial", "optimized", "surrogate Q"} <= set(texts)
    import matplotlib.pyplot as plt

    plt.close(fig)


MACHINE_PATH = re.compile(r"(^|[^\w.~])/(work|root|home|tmp|Users)/")


def test_no_page_names_a_machine_specific_absolute_path():
    pages = [ROOT / "README.md", *ROOT.glob("benchmarks/results/*.md")]
    pages += ROOT.glob("benchmarks/results/*/LEADERBOARD.md")
    generated = ("_build", "_generated", "envs", "results")
    pages += [
        p
        for p in (ROOT / "docs").rglob("*.md")
        if p.relative_to(ROOT / "docs").parts[0] not in generated
    ]
    found = [
        f"{p.relative_to(ROOT)}:{n}: {line.strip()}"
        for p in pages
        for n, line in enumerate(p.read_text().splitlines(), 1)
        if MACHINE_PATH.search(line)
    ]
    assert not found


def test_docs_math_is_mathml_made_at_build_time_with_no_network(tmp_path):
    """A one-page site with the docs' own math set-up: MathML in the page, no script."""
    pytest.importorskip("latex2mathml")
    pytest.importorskip("myst_parser")
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(ROOT / 'docs' / '_ext')!r})\n"
        'extensions = ["myst_parser", "mathml"]\n'
        'myst_enable_extensions = ["dollarmath"]\n'
        'html_math_renderer = "mathml"\n'
    )
    (src / "index.md").write_text(
        "# Math\n\nA scale in $[0.5, 1.5]$ and a reward\n\n$$r = w_{forward} \\cdot dx/dt$$\n"
    )
    done = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(src), str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    page = (tmp_path / "out" / "index.html").read_text()
    assert page.count("<math") == 2 and 'display="block"' in page
    assert "<mn>0.5</mn>" in page and "\\(" not in page
    scripts = re.findall(r'<script[^>]*src="([^"]+)"', page)
    assert not [s for s in scripts if "mathjax" in s.lower() or s.startswith(("http", "//"))]
    # The real site uses the same renderer.
    conf = (ROOT / "docs" / "conf.py").read_text()
    assert 'html_math_renderer = "mathml"' in conf and "sphinx.ext.mathjax" not in conf
