"""Sphinx configuration of the C2 co-design suite's documentation.

Build (offline, warnings are errors): ``python -m sphinx -W -b html docs docs/_build/html``.
Nothing on the built pages loads from the network: the math is MathML made at build time
(``docs/_ext/mathml.py``), the theme's files are in ``_static``.
The env pages, the config and method tables and the results pages are generated from the code
and ``benchmarks/results`` at build time by ``docs/_ext/c2docs.py``.
"""

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(DOCS.parent))
# Envs are only built, never rendered, here; pybullet's and MuJoCo's imports need no display.
os.environ.setdefault("MUJOCO_GL", "egl")

project = "C2 co-design suite"
author = "C2 co-design suite developers"
try:
    from importlib import metadata

    release = metadata.version("c2-codesign")
except Exception:  # pragma: no cover - a source tree that is not installed
    release = "unknown"
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "mathml",  # docs/_ext/mathml.py: math as MathML at build time, no CDN
    "sphinxarg.ext",
    "c2docs",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "_generated", "README.md"]
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
html_math_renderer = "mathml"
# The committed leaderboards go from "##" to "####" under some groups; they are generated
# reports, shown as they are.
suppress_warnings = ["myst.header"]

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "show-inheritance": True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False

# Keep "--flag" as typed: no en dashes from "--" (quotes and ellipses are still curled).
smartquotes_action = "qe"

html_theme = "furo"
html_title = "C2 co-design suite"
html_static_path = ["_static"]
html_css_files = ["c2.css"]  # tables whose code wraps to fit the page
