"""The docs' own check that the built site renders its math offline (issue 49).

The math is MathML made at build time (``docs/_ext/mathml.py``), so a page needs neither
JavaScript nor the network for it. This script checks a built site:

* every page's text (outside code) is free of raw TeX delimiters ``\\(``, ``\\)``, ``\\[``,
  ``\\]``, which MathJax would have replaced and which an offline page showed before;
* the env pages hold MathML ``<math>`` elements: :data:`MATH_PAGE` at least
  :data:`MIN_MATH` of them, every env page with a formula one per ``class="math"`` span;
* no page loads a script, style sheet or image from the network (``http:``, ``https:`` or
  ``//``);
* with ``--screenshot PNG`` (headless Chromium, ``chromium`` or ``CHROMIUM=path``): a picture
  of :data:`MATH_PAGE` as a browser draws it, and the picture is not blank.

Usage::

    python -m sphinx -b html docs /tmp/site             # or let --build do it
    python docs/check_render.py docs/_build/html --screenshot docs/_build/env-page.png
    python docs/check_render.py --build /tmp/site       # build, then check

Exit status 0 when every check holds, 1 with one line per failure otherwise. The test is
``tests/test_docs_render.py`` (the browser part skipped, with the reason, where Chromium is
not installed).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

DOCS = Path(__file__).resolve().parent
MATH_PAGE = "envs/C2HalfCheetah-v0.html"  # its design parameters' range and reward are math
DOCSTRING_START = '<hr class="docutils" />'  # an env page: generated part above, docstring below
MIN_MATH = 3
RAW_TEX = ("\\(", "\\)", "\\[", "\\]")
_SKIPPED = {"code", "pre", "script", "style", "math", "kbd", "samp"}  # text not checked there
_NETWORK = ("http:", "https:", "//")


class _Page(HTMLParser):
    """A page's text outside code, its ``<math>`` count and its network loads."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.text: list[str] = []
        self.math = 0
        self.math_spans = 0
        self.loads: list[str] = []
        self._skipping = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        if tag == "math":
            self.math += 1
        if "math" in (values.get("class") or "").split():
            self.math_spans += 1
        if tag in _SKIPPED:
            self._skipping += 1
        loaded = (
            values.get("src")
            if tag in ("script", "img")
            else values.get("href")
            if tag == "link"
            else None
        )
        if loaded and loaded.startswith(_NETWORK):
            self.loads.append(f"<{tag}> {loaded}")

    def handle_endtag(self, tag: str) -> None:
        if tag in _SKIPPED and self._skipping:
            self._skipping -= 1

    def handle_data(self, data: str) -> None:
        if not self._skipping:
            self.text.append(data)


def read_page(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def check_site(site: Path) -> list[str]:
    """Every failure of the text checks on the built ``site``, one line each."""
    site = Path(site)
    pages = sorted(site.rglob("*.html"))
    if not pages:
        return [f"{site}: no HTML pages (build the site first, or pass --build)"]
    failures = []
    for path in pages:
        name = path.relative_to(site).as_posix()
        page = read_page(path)
        text = "".join(page.text)
        for delimiter in RAW_TEX:
            at = text.find(delimiter)
            if at >= 0:
                context = " ".join(text[max(0, at - 30) : at + 40].split())
                failures.append(f"{name}: raw TeX {delimiter!r} in the text: ...{context}...")
                break
        if page.math_spans != page.math and name.startswith("envs/"):
            failures.append(
                f"{name}: {page.math_spans} formulas but {page.math} MathML elements "
                "(a formula was not converted)"
            )
        failures += [f"{name}: loads from the network: {load}" for load in page.loads]
    math_page = site / MATH_PAGE
    if not math_page.is_file():
        failures.append(f"{MATH_PAGE}: missing from {site}")
    elif read_page(math_page).math < MIN_MATH:
        failures.append(
            f"{MATH_PAGE}: {read_page(math_page).math} MathML <math> elements, "
            f"expected at least {MIN_MATH}"
        )
    return failures


def chromium() -> str | None:
    """The headless browser: ``$CHROMIUM``, else ``chromium`` / ``chromium-browser`` /
    ``google-chrome`` on the path, else ``None``."""
    if os.environ.get("CHROMIUM"):
        return os.environ["CHROMIUM"]
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(site: Path, out: Path, size: tuple[int, int] = (1280, 900)) -> list[str]:
    """Draw :data:`MATH_PAGE` in headless Chromium into ``out`` (PNG), from its docstring part
    on (the part of the page with the formulas: the generated tables and pictures above it
    are left out of the picture); failures, one line each (none where the picture was made
    and is not blank)."""
    browser = chromium()
    if browser is None:
        return ["no headless browser: install chromium or set CHROMIUM"]
    out = Path(out).resolve()
    out.unlink(missing_ok=True)
    page = Path(site).resolve() / MATH_PAGE
    text = page.read_text(encoding="utf-8")
    start = text.find("</h1>") + len("</h1>")
    end = text.find(DOCSTRING_START, start)
    if start < len("</h1>") or end < 0:
        return [f"{MATH_PAGE}: no title or no {DOCSTRING_START!r}: the page changed shape"]
    # Beside the page, so that its style sheets and images resolve as the page's do.
    part = page.with_name(f".check_render-{page.name}")
    part.write_text(text[:start] + text[end:], encoding="utf-8")
    try:
        with tempfile.TemporaryDirectory() as profile:  # nothing left in a browser profile
            command = [
                browser,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--hide-scrollbars",
                f"--user-data-dir={profile}",
                f"--screenshot={out}",
                f"--window-size={size[0]},{size[1]}",
                part.as_uri(),
            ]
            result = subprocess.run(command, capture_output=True, text=True, timeout=120)
    finally:
        part.unlink(missing_ok=True)
    if not out.is_file():
        return [f"{browser} wrote no screenshot (exit {result.returncode}): {result.stderr[-300:]}"]
    return _blank(out, size)


def _blank(png: Path, size: tuple[int, int]) -> list[str]:
    from PIL import Image

    with Image.open(png) as image:
        if image.size != size:
            return [f"{png}: {image.size[0]}x{image.size[1]}, not {size[0]}x{size[1]}"]
        low, high = image.convert("L").getextrema()
    return [f"{png}: blank (every pixel {low})"] if low == high else []


def build(site: Path) -> None:
    """``python -m sphinx -q -b html docs SITE`` (offline; the docs extra installed)."""
    subprocess.run(
        [sys.executable, "-m", "sphinx", "-q", "-b", "html", str(DOCS), str(site)], check=True
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("site", type=Path, help="the built HTML site (sphinx -b html's output)")
    parser.add_argument("--build", action="store_true", help="build the site there first")
    parser.add_argument("--screenshot", type=Path, default=None, metavar="PNG")
    args = parser.parse_args(argv)
    if args.build:
        build(args.site)
    failures = check_site(args.site)
    if args.screenshot is not None:
        failures += screenshot(args.site, args.screenshot)
    for failure in failures:
        print(f"check_render: {failure}", file=sys.stderr)
    if not failures:
        shot = f"; screenshot {args.screenshot}" if args.screenshot else ""
        print(f"check_render: {args.site}: math rendered as MathML, nothing from the network{shot}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
