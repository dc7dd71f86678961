"""The docs' own render check (``docs/check_render.py``, issue 49): on the built site the math
is MathML, no raw ``\\(`` TeX delimiter is left in any page's text, nothing loads from the
network, and headless Chromium draws the env page with its formulas.

The site is built once for the module (``python -m sphinx -q -b html``; skipped, with the
reason, where Sphinx or the docs extra is missing); the browser test is skipped, with the
reason, where no Chromium is installed."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
sys.path.insert(0, str(DOCS))

import check_render  # noqa: E402


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    for module in ("sphinx", "myst_parser", "furo", "latex2mathml", "sphinxarg"):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} is not installed (pip install -e '.[docs]')")
    site = tmp_path_factory.mktemp("site")
    check_render.build(site)
    return site


def test_the_built_site_has_mathml_and_no_raw_tex(site: Path) -> None:
    assert check_render.check_site(site) == []
    page = check_render.read_page(site / check_render.MATH_PAGE)
    assert page.math >= check_render.MIN_MATH and page.math == page.math_spans
    assert "[0.5, 1.5]" not in "".join(page.text).split("each in")[1][:40]  # it is math now


def test_the_check_finds_raw_tex_a_missing_formula_and_a_cdn(site: Path, tmp_path: Path) -> None:
    broken = tmp_path / "site"
    shutil.copytree(site, broken)
    page = broken / check_render.MATH_PAGE
    text = page.read_text()
    first = text.index('<span class="math')
    end = text.index("</span>", first) + len("</span>")
    cdn = '<script src="https://cdn.example/mathjax.js"></script></head>'
    raw = '<span class="math notranslate nohighlight">\\([0.5, 1.5]\\)</span>'
    page.write_text((text[:first] + raw + text[end:]).replace("</head>", cdn, 1))
    failures = check_render.check_site(broken)
    name = check_render.MATH_PAGE
    assert any(f.startswith(f"{name}: raw TeX '\\\\('") for f in failures), failures
    assert any("formulas but" in f and f.startswith(name) for f in failures), failures
    assert f"{name}: loads from the network: <script> https://cdn.example/mathjax.js" in failures
    assert check_render.main([str(broken)]) == 1


@pytest.mark.skipif(
    check_render.chromium() is None, reason="no chromium installed (apt-get install chromium)"
)
def test_headless_chromium_draws_the_env_page_with_its_math(site: Path, tmp_path: Path) -> None:
    shot = tmp_path / "env.png"
    assert check_render.screenshot(site, shot) == []
    from PIL import Image

    with Image.open(shot) as image:
        assert image.size == (1280, 900)
        assert len(set(image.convert("L").getdata())) > 16  # text and figures, not a blank page
    assert not list((site / "envs").glob(".check_render-*"))  # its page copy is removed
    completed = subprocess.run(
        [sys.executable, str(DOCS / "check_render.py"), str(site), "--screenshot", str(shot)],
        capture_output=True,
        text=True,
    )
    assert completed.returncode == 0 and "math rendered as MathML" in completed.stdout
