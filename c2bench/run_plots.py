"""A run's own figures: evaluation return per design iteration, beta per training episode and
the designs over the iterations (``designs.png``). Drawn after every design iteration while the
run runs (:mod:`c2bench.live`) and once more at its end; each is written through a temp file
and a rename, so a viewer reading it mid-run sees the old or the new figure.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

from c2algos.codesign.records import SOURCES
from c2bench.rundir import atomic_write_bytes

_MARKERS = dict(zip(SOURCES, "so^D", strict=True))  # by design source


def _figure():
    """A figure and its axes, outside pyplot: no backend is chosen or changed for the process."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), dpi=110)
    return fig, fig.subplots()


def _save(fig: Any, path: Path) -> None:
    """``fig`` as a PNG at ``path``, through a temp file and a rename."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    atomic_write_bytes(Path(path), buffer.getvalue())


def designs_figure(records: list[dict[str, Any]], title: str = ""):
    """The figure of ``eval_return.png`` (see :func:`plot_designs`), outside pyplot."""
    from matplotlib.ticker import MaxNLocator

    fig, ax = _figure()
    its = [r["iteration"] for r in records]
    ax.plot(its, [r["eval_return"] for r in records], color="tab:blue", lw=1.5, label="eval return")
    for source, marker in _MARKERS.items():
        pts = [(r["iteration"], r["eval_return"]) for r in records if r["source"] == source]
        if pts:
            ax.scatter(
                *zip(*pts, strict=True), marker=marker, color="tab:blue", zorder=3, label=source
            )
    ax.set_xlabel("design iteration")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("evaluation return")
    handles, labels = ax.get_legend_handles_labels()
    surrogate = [(r["iteration"], r["surrogate"]) for r in records if r["surrogate"] is not None]
    if surrogate:
        ax2 = ax.twinx()
        ax2.plot(
            *zip(*surrogate, strict=True),
            color="tab:orange",
            ls="--",
            marker=".",
            label="surrogate Q",
        )
        ax2.set_ylabel("surrogate (population Q)", color="tab:orange")
        more = ax2.get_legend_handles_labels()
        handles, labels = handles + more[0], labels + more[1]
    ax.set_title(title)
    # The legend goes below the axes, in a row: inside them it hid points (the last, often).
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot_designs(records: list[dict[str, Any]], path: Path, title: str = "") -> None:
    """``eval_return.png``: eval return per iteration, marked by source, and the surrogate
    (the legend below the axes, where it hides no point)."""
    _save(designs_figure(records, title), path)


def plot_beta(rows: list[dict[str, Any]], path: Path, title: str = "") -> None:
    """``beta.png``: the adaptive BC weight after each training episode, iterations shaded."""
    betas = [(i, r["beta"]) for i, r in enumerate(rows) if r["beta"] is not None]
    if not betas:
        return
    fig, ax = _figure()
    ax.plot(*zip(*betas, strict=True), color="tab:purple", lw=1.2)
    starts = [i for i, r in enumerate(rows) if r["episode"] == 0]
    for k, start in enumerate(starts):
        if k % 2:
            end = starts[k + 1] if k + 1 < len(starts) else len(rows)
            ax.axvspan(start - 0.5, end - 0.5, color="0.92", zorder=0)
    ax.set_xlabel("training episode (shaded: alternate design iterations)")
    ax.set_ylabel("beta (BC weight of the individual)")
    ax.set_ylim(-0.02, max(1.02, max(b for _, b in betas) + 0.02))
    ax.set_title(title)
    fig.tight_layout()
    _save(fig, path)


def design_history_figure(
    records: list[dict[str, Any]],
    bounds: dict[str, tuple[float, float]] | None = None,
    title: str = "",
):
    """The figure of ``designs.png`` (see :func:`plot_design_history`), outside pyplot."""
    from matplotlib import colormaps
    from matplotlib.ticker import MaxNLocator

    fig, ax = _figure()
    names = list(records[0]["morph"]) if records else []
    its = [r["iteration"] for r in records]
    cmap = colormaps["tab20" if len(names) > 10 else "tab10"]
    for k, name in enumerate(names):
        low, high = (bounds or {}).get(name, (0.0, 1.0))
        span = (high - low) or 1.0
        ax.plot(
            its,
            [(r["morph"][name] - low) / span for r in records],
            color=cmap(k % cmap.N),
            lw=1.2,
            marker=".",
            label=name,
        )
    for source, marker in _MARKERS.items():  # which iterations were searched, which initial
        at = [r["iteration"] for r in records if r["source"] == source]
        if at:
            ax.scatter(at, [-0.06] * len(at), marker=marker, color="0.4", s=14, label=source)
    ax.set_xlabel("design iteration")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("design parameter, within its bounds" if bounds else "design parameter")
    if bounds:
        ax.set_ylim(-0.1, 1.05)
        ax.set_yticks([0, 0.5, 1], ["lower bound", "middle", "upper bound"])
    ax.set_title(title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), fontsize=7, frameon=False)
    fig.tight_layout()
    return fig


def plot_design_history(
    records: list[dict[str, Any]],
    path: Path,
    bounds: dict[str, tuple[float, float]] | None = None,
    title: str = "",
) -> None:
    """``designs.png``: every design parameter per iteration, as a fraction of its bounds
    (``bounds``: name -> (low, high); without them, raw values), the source of each design
    marked below."""
    if not records:
        return
    _save(design_history_figure(records, bounds, title), path)
