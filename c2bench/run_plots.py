"""A run's own figures: evaluation return per design iteration, beta per training episode."""

from __future__ import annotations

from pathlib import Path
from typing import Any

_MARKERS = {"initial": "s", "optimized": "o", "random": "^", "sequence": "D"}


def _figure():
    """A figure and its axes, outside pyplot: no backend is chosen or changed for the process."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), dpi=110)
    return fig, fig.subplots()


def plot_designs(records: list[dict[str, Any]], path: Path, title: str = "") -> None:
    """``eval_return.png``: eval return per iteration, marked by source, and the surrogate."""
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
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)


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
    fig.savefig(path)
