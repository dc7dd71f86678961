"""The run's PNG: evaluation return (and the surrogate's prediction) per design iteration."""

from __future__ import annotations

from pathlib import Path
from typing import Any

_MARKERS = {"initial": "s", "optimized": "o", "random": "^"}


def plot_designs(records: list[dict[str, Any]], path: Path, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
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
    plt.close(fig)
