"""The leaderboard's figures (PNG, matplotlib's Agg canvas, no pyplot state), from tables.

Per table (``SLUG`` = ``[GROUP_]ENV``), under ``plots/``:

* ``returns_SLUG.png``: evaluation return of the chosen design against the design iteration
  (0-based), per method, mean +- std over seeds; a dotted line ends the initial designs.
* ``designs_SLUG.png``: the chosen designs. Where the design has a front and a rear leg
  length (the quadruped), the paper's scatter of one against the other, coloured by
  iteration, over all seeds; otherwise a heatmap of every parameter over the iterations for
  each method's best seed.
* ``budget_SLUG.png``: best evaluation return so far against env steps, per method (not for
  an ablation group: its designs are a fixed sequence, chosen by no method).
* ``beta_SLUG.png``: the individual's BC weight per training episode, one panel per method
  (control arms included); a dotted line ends the initial designs' episodes.
* ``probe_SLUG.png``, where runs have ``probe.jsonl``: the Spearman correlation between the
  surrogate's scores of the held-out probe designs and their zero-shot returns, and the
  surrogate's overestimation, against the design iteration, per method (mean +- std over seeds).
* ``ablation_SLUG.png``, for a group that runs one of the paper's ablations: the return of
  each training episode against the episode, one panel per design, as the paper draws it;
  episodes collected by the population policy are marked x, the evaluation returns after
  the design's training are drawn at its right end (individual: o, population: *).

The run-level figures (``eval_return.png``, ``beta.png`` in each run directory) are
:mod:`c2bench.run_plots`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from c2bench.leaderboard.aggregate import Report, Table


def make_plots(report: Report, out_dir: Path) -> dict[str, list[Path]]:
    """Draw every figure that the tables allow; returns table slug -> image paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    images: dict[str, list[Path]] = {}
    for table in report.tables:
        if not table.methods:
            continue
        paths = [
            plot_return_curves(table, out_dir / f"returns_{table.slug}.png"),
            plot_design_choices(table, out_dir / f"designs_{table.slug}.png"),
        ]
        if table.budget_matched is not None:
            paths.append(plot_budget_matched(table, out_dir / f"budget_{table.slug}.png"))
        if table.betas:
            paths.append(plot_beta_by_method(table, out_dir / f"beta_{table.slug}.png"))
        if table.probes:
            paths.append(plot_probe(table, out_dir / f"probe_{table.slug}.png"))
        if table.ablation is not None:
            paths.append(plot_ablation(table, out_dir / f"ablation_{table.slug}.png"))
        images[table.slug] = paths
    return images


def _colors(methods: Sequence[str]) -> dict[str, tuple]:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if len(methods) <= 10 else "tab20"]
    return {m: cmap(i % cmap.N) for i, m in enumerate(methods)}


def _curve(ax, series: Sequence[Sequence[float]], label: str, color, x0: int = 0) -> None:
    """Mean over the series that reach each x (from ``x0``), with a +- std band."""
    length = max(len(s) for s in series)
    x = np.arange(x0, x0 + length)
    reached = [np.array([s[i] for s in series if len(s) > i]) for i in range(length)]
    mean = np.array([v.mean() for v in reached])
    std = np.array([v.std(ddof=1) if v.size > 1 else 0.0 for v in reached])
    ax.plot(x, mean, marker="o" if length < 30 else None, ms=3, label=label, color=color)
    ax.fill_between(x, mean - std, mean + std, alpha=0.2, color=color)


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=120)
    return path


def plot_return_curves(table: Table, path: Path) -> Path:
    """Evaluation return of the chosen design against the design iteration, per method."""
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    colors = _colors(list(table.methods))
    for m, s in table.methods.items():
        _curve(ax, [r.returns for r in s.runs], f"{m} (n={s.n_seeds})", colors[m])
    initial = int(table.runs[0].config.get("n_initial_designs", 0))
    if 0 < initial < max(len(r.designs) for r in table.runs):
        ax.axvline(initial - 0.5, color="0.5", ls=":", lw=1)
    ax.set_xlabel("design iteration (0-based; dotted: end of the initial designs)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("evaluation return")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    ax.set_title(f"{table.title}: return of the chosen design (mean ± std over seeds)")
    return _save(fig, path)


def _front_rear(names: Sequence[str]) -> tuple[str, str] | None:
    """The front and rear leg-length parameters, where the design has them."""
    front = [n for n in names if "front" in n and "length" in n]
    rear = [n for n in names if ("rear" in n or "hind" in n) and "length" in n]
    return (front[0], rear[0]) if len(front) == 1 and len(rear) == 1 else None


# The designs figure: panels in rows of at most this many, each wide enough for its labels
# when the page shows the figure at its text width (about 800 px of this 1440 px figure).
DESIGN_COLUMNS = 2
_PANEL_SIZE = (6.0, 3.6)  # inches (at 120 dpi) of one method's panel
_FONT = 12  # points: tick labels, axis labels and panel titles


def plot_design_choices(table: Table, path: Path) -> Path:
    """The designs chosen over the iterations, one panel per method, in rows of
    :data:`DESIGN_COLUMNS`; the heatmaps share one colour scale and one colour bar."""
    methods = list(table.methods)
    names = list(table.methods[methods[0]].runs[0].designs[0]["morph"])
    pair = _front_rear(names)
    columns = min(DESIGN_COLUMNS, len(methods))
    rows = -(-len(methods) // columns)
    fig = Figure(
        figsize=(_PANEL_SIZE[0] * columns, _PANEL_SIZE[1] * rows + 0.6), layout="constrained"
    )
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    for ax in axes[len(methods) :]:
        ax.set_axis_off()
    # The best of the longest runs: a partial run's few designs say little.
    best = {
        m: max(table.methods[m].runs, key=lambda r: (len(r.designs), float(np.mean(r.returns))))
        for m in methods
    }
    matrices = {
        m: np.array([[d["morph"][n] for d in best[m].designs] for n in names]) for m in methods
    }
    # Centred on the stock design (1.0) over at least the c2envs range [0.5, 1.5].
    spread = max([0.5] + [float(np.abs(x - 1.0).max()) for x in matrices.values()])
    last = max(d["iteration"] for s in table.methods.values() for r in s.runs for d in r.designs)
    image = None
    for ax, method in zip(axes, methods, strict=False):
        runs = table.methods[method].runs
        ax.tick_params(labelsize=_FONT - 1)
        if pair is not None:
            points = [
                (d["morph"][pair[0]], d["morph"][pair[1]], d["iteration"])
                for r in runs
                for d in r.designs
            ]
            x, y, k = np.array(points).T
            image = ax.scatter(
                x, y, c=k, cmap="viridis", vmin=0, vmax=last, edgecolors="k", linewidths=0.3
            )
            ax.set_xlabel(pair[0], fontsize=_FONT)
            ax.set_ylabel(pair[1], fontsize=_FONT)
            ax.set_title(f"{method} ({len(runs)} seeds)", fontsize=_FONT)
        else:
            matrix = matrices[method]
            image = ax.imshow(
                matrix, aspect="auto", cmap="coolwarm", vmin=1 - spread, vmax=1 + spread
            )
            ax.set_yticks(range(len(names)), names)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True, nbins=10))
            ax.set_xlabel("design iteration", fontsize=_FONT)
            ax.set_title(f"{method} (seed {best[method].seed})", fontsize=_FONT)
    label = "design iteration" if pair is not None else "scale factor (1: the stock design)"
    bar = fig.colorbar(image, ax=axes[: len(methods)].tolist(), shrink=min(1.0, 0.5 + 0.25 * rows))
    bar.set_label(label, fontsize=_FONT)
    bar.ax.tick_params(labelsize=_FONT - 1)
    fig.suptitle(f"{table.title}: chosen designs", fontsize=_FONT + 2)
    return _save(fig, path)


def plot_budget_matched(table: Table, path: Path) -> Path:
    """Best evaluation return so far against env steps, per method."""
    view = table.budget_matched
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    colors = _colors(list(table.methods))
    for m, curve in view.curves.items():
        if len(curve.steps):
            ax.step(curve.steps, curve.mean, where="post", color=colors[m], label=m)
            ax.fill_between(
                curve.steps,
                curve.mean - curve.std,
                curve.mean + curve.std,
                step="post",
                alpha=0.2,
                color=colors[m],
            )
    ax.axvline(view.budget, color="0.5", ls=":", lw=1)
    ax.set_xlabel("env steps (dotted: the budget every run reached)")
    ax.set_ylabel("best evaluation return so far")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    ax.set_title(f"{table.title}: budget-matched (mean ± std over seeds)")
    return _save(fig, path)


def plot_beta_by_method(table: Table, path: Path) -> Path:
    """The individual's BC weight per training episode, each seed and the mean, per method."""
    betas = table.betas
    fig = Figure(figsize=(4.5 * len(betas), 3.6), layout="constrained")
    axes = fig.subplots(1, len(betas), squeeze=False)[0]
    colors = _colors(list(table.methods))
    config = table.runs[0].config
    initial = int(config.get("n_initial_designs", 0)) * int(config.get("initial_episodes", 0))
    for ax, (m, stats) in zip(axes, betas.items(), strict=True):
        for series in stats.series.values():
            ax.plot(series, color=colors[m], alpha=0.35, lw=0.8)
        _curve(ax, list(stats.series.values()), "mean over seeds", colors[m])
        ax.set_ylim(-0.02, max(1.02, max(max(s) for s in stats.series.values()) + 0.02))
        if 0 < initial < max(len(s) for s in stats.series.values()):
            ax.axvline(initial - 0.5, color="0.5", ls=":", lw=1)
            ax.set_xlabel("training episode (dotted: end of the initial designs)")
        else:
            ax.set_xlabel("training episode")
        ax.set_ylabel("beta")
        ax.set_title(f"{m}: {100 * stats.inside:.0f} % of {stats.n} in (0, 1)", fontsize="medium")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{table.title}: BC weight of the individual per training episode")
    return _save(fig, path)


def plot_probe(table: Table, path: Path) -> Path:
    """Surrogate fidelity on the held-out probe designs against the design iteration."""
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    colors = _colors(list(table.methods))
    panels = (
        ("rho", "Spearman(score, zero-shot return)"),
        ("overestimation", "score - discounted return"),
    )
    for ax, (name, label) in zip(axes, panels, strict=True):
        for m, probe in table.probes.items():
            values = getattr(probe, name)
            x = np.array(sorted(values))
            if not x.size:
                continue
            seeds = [np.array(list(values[i].values())) for i in x]
            mean = np.array([v.mean() for v in seeds])
            std = np.array([v.std(ddof=1) if v.size > 1 else 0.0 for v in seeds])
            ax.plot(
                x, mean, marker="o", ms=3, color=colors[m], label=f"{m} (n={len(probe.seed_rho)})"
            )
            ax.fill_between(x, mean - std, mean + std, alpha=0.2, color=colors[m])
        ax.set_xlabel("design iteration (0-based)")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].axhline(0.0, color="0.5", lw=1)
    axes[0].legend(fontsize="small")
    fig.suptitle(f"{table.title}: the surrogate on held-out probe designs (mean ± std over seeds)")
    return _save(fig, path)


def plot_ablation(table: Table, path: Path) -> Path:
    """The paper's ablation figure: training-episode returns, one panel per design."""
    ablation = table.ablation
    panels = ablation.iterations
    fig = Figure(figsize=(3.6 * len(panels), 3.8), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False, sharey=True)[0]
    colors = _colors(list(ablation.methods))
    for ax, i in zip(axes, panels, strict=True):
        for m, stats in ablation.methods.items():
            series = stats.train.get(i, [])
            if not series:
                continue
            _curve(ax, series, stats.label, colors[m])
            collected = [k for k, by_pop in enumerate(stats.population_collected[i]) if by_pop]
            if collected:
                means = [np.mean([s[k] for s in series if len(s) > k]) for k in collected]
                ax.scatter(collected, means, marker="x", color=colors[m], zorder=3)
            end = max(len(s) for s in series)
            if i in stats.eval_individual:
                ax.scatter([end], [np.mean(stats.eval_individual[i])], marker="o", color=colors[m])
            if i in stats.eval_population:
                ax.scatter(
                    [end + 0.5], [np.mean(stats.eval_population[i])], marker="*", s=90,
                    color=colors[m], edgecolors="k", linewidths=0.4,
                )  # fmt: skip
        read = "" if i in ablation.read else " (not read by the paper)"
        ax.set_title(f"design iteration {i}{read}", fontsize="medium")
        ax.set_xlabel("training episode of the design")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("episode return")
    axes[0].legend(fontsize="small")
    fig.suptitle(
        f"{table.title}: {ablation.spec.title}\n(mean ± std over seeds; x: collected by the "
        "population policy; o / *: individual / population evaluation after training)",
        fontsize="medium",
    )
    return _save(fig, path)
