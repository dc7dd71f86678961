"""Math rendered at build time: each ``$...$`` / ``$$...$$`` (MyST's dollarmath) and ``:math:``
becomes MathML in the HTML (``latex2mathml``, pure Python), which browsers draw natively.

The site then needs no JavaScript and no network for its math (Sphinx's default, MathJax,
loads from a CDN, so offline a page showed raw ``\\([0.5, 1.5]\\)``). A formula that
``latex2mathml`` cannot convert is shown as its LaTeX source in ``<code>``, with a warning (an
error under ``sphinx -W``). Selected in ``conf.py``: ``html_math_renderer = "mathml"``.
"""

from __future__ import annotations

import html
from typing import Any

from docutils import nodes
from sphinx.util import logging

logger = logging.getLogger(__name__)


def to_mathml(latex: str, display: bool = False) -> str | None:
    """``latex`` as a ``<math>`` element (``display``: a block), or ``None`` where it fails."""
    from latex2mathml.converter import convert

    try:
        return convert(latex.strip(), display="block" if display else "inline")
    except Exception:  # noqa: BLE001 - any parse error of the converter
        return None


def _render(self: Any, node: nodes.Element, display: bool) -> None:
    latex = node.astext()
    mathml = to_mathml(latex, display)
    if mathml is None:
        logger.warning("math not converted to MathML: %r", latex, location=node)
        mathml = f"<code>{html.escape(latex)}</code>"
    if display:
        self.body.append(self.starttag(node, "div", CLASS="math notranslate nohighlight"))
        self.body.append(mathml + "</div>\n")
    else:
        self.body.append(f'<span class="math notranslate nohighlight">{mathml}</span>')
    raise nodes.SkipNode


def visit_math(self: Any, node: nodes.Element) -> None:
    _render(self, node, display=False)


def visit_displaymath(self: Any, node: nodes.Element) -> None:
    _render(self, node, display=True)


def setup(app: Any) -> dict[str, Any]:
    app.add_html_math_renderer("mathml", (visit_math, None), (visit_displaymath, None))
    return {"parallel_read_safe": True, "parallel_write_safe": True}
