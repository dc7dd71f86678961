"""The Q-surrogate along the Ant's diagonal (every scale from 0.5 to 1.5), before and after the guard.

Runs a short C2 run of C2Ant-v0 in this process (the initial designs only, by the paper's rule:
the default design, then uniform draws, whose mean scale stays near 1), then scores the
designs ``s * (1, ..., 1)`` for ``s`` in [0.5, 1.5] with what the first later design's search
would see: the plain surrogate (Q1, paper Eq. 10), the ``twin-lcb`` guard (the min of the twin
critics) and the ``trust-region`` guard's box around the best initial design (the part of the
diagonal inside it). The committed ``tenth`` runs keep no checkpoints (their networks are not in
git), so the figure comes from this run, not from them. Writes ``diagonal.json`` (the curves,
the initial designs' mean scales and the run's settings) beside the figure's data under
``--out`` and the figure to ``--figure``.

    python benchmarks/surrogate_diagonal.py            # a few minutes on two cores
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch as th

import c2envs  # noqa: F401  (registers the C2 envs)
from c2algos.codesign import CoDesign
from c2algos.codesign.guard import TrustRegion, guarded_search, lcb_objective
from c2algos.codesign.search import SEARCHES, SearchRequest
from c2bench import resolve_config

SCHEDULE = {  # a short run: 5 initial designs x 8 episodes of 200 steps
    "episode_length": 200,
    "design_iterations": 5,
    "n_initial_designs": 5,
    "initial_episodes": 8,
    "ind_updates_per_episode": 200,
    "pop_updates_per_episode": 200,
    "eval_episodes": 1,
}


class Designs:
    """Keeps the design records; prints one line per design."""

    def __init__(self):
        self.records = []

    def on_episode(self, row, chunk):
        pass

    def on_design(self, record, is_best):
        self.records.append(record)
        print(f"design {record['iteration']}: return {record['eval_return']:.1f}", flush=True)

    def should_stop(self):
        return False


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/guard_diagonal"))
    parser.add_argument("--figure", type=Path, default=Path("docs/images/surrogate_diagonal.png"))
    parser.add_argument(
        "--plot-only", action="store_true", help="redraw the figure from --out's diagonal.json"
    )
    args = parser.parse_args()
    if args.plot_only:
        plot(json.loads((args.out / "diagonal.json").read_text()), args.figure)
        return
    th.set_num_threads(1)
    config = resolve_config("C2Ant-v0", "c2", "tenth", args.seed, "cpu", SCHEDULE)
    start = time.perf_counter()
    loop = CoDesign(config)
    designs_seen = Designs()
    loop.run(designs_seen)
    wall = time.perf_counter() - start
    trainer, space = loop.trainer, loop.space
    surrogate = trainer.surrogate(config.surrogate_states, np.random.default_rng(args.seed))
    scales = np.linspace(0.5, 1.5, 101)
    designs = scales[:, None] * np.ones(len(loop.names))
    heads = surrogate.heads(designs)
    region = TrustRegion.from_config(config)
    best = np.array([loop.progress.best["morph"][n] for n in loop.names])
    low, high = region.box(best, space.low, space.high)
    inside = np.all((designs >= low - 1e-12) & (designs <= high + 1e-12), axis=1)
    # The line from the best initial design (the trust region's centre) to the all-max corner.
    t = np.linspace(0.0, 1.0, 101)
    line = best + t[:, None] * (space.high - best)
    in_box = np.all((line >= low - 1e-12) & (line <= high + 1e-12), axis=1)
    line_heads = surrogate.heads(line)
    seen = np.array([list(r["morph"].values()) for r in designs_seen.records])
    chosen = {}
    for guard in ("none", "twin-lcb", "trust-region", "twin-lcb+trust-region"):
        objective, lo, hi = guarded_search(
            guard,
            surrogate,
            space.low,
            space.high,
            k=config.guard_lcb_k,
            region=TrustRegion.from_config(config),
            incumbent=best,
        )
        request = SearchRequest(
            config=config,
            iteration=config.n_initial_designs,
            low=lo,
            high=hi,
            names=loop.names,
            rng=np.random.default_rng(args.seed),
            seed=args.seed,
            surrogate=objective,
            study_name="diagonal",
            sampler="gp-ucb",
        )
        design = SEARCHES["bo"].propose(request)
        chosen[guard] = {
            "design": np.round(design, 4).tolist(),
            "mean_scale": round(float(design.mean()), 4),
            "at_a_bound": round(
                float(np.mean(np.isclose(design, space.low) | np.isclose(design, space.high))), 3
            ),
            "distance_to_data": round(float(np.linalg.norm(seen - design, axis=1).min()), 4),
        }
        print(guard, chosen[guard], flush=True)
    result = {
        "env_id": config.env_id,
        "seed": args.seed,
        "profile": "tenth",
        "overrides": SCHEDULE,
        "wall_s": round(wall, 1),
        "scales": scales.tolist(),
        "q1": heads[:, 0].tolist(),
        "q2": heads[:, 1].tolist(),
        "twin_lcb": lcb_objective(surrogate, 1.0)(designs).tolist(),
        "trust_region_length": region.length,
        "trust_region_diagonal": [float(scales[inside].min()), float(scales[inside].max())]
        if inside.any()
        else None,
        "best_initial_design": best.tolist(),
        "line_t": t.tolist(),
        "line_q1": line_heads[:, 0].tolist(),
        "line_twin_lcb": line_heads.min(axis=1).tolist(),
        "line_in_trust_region": [float(t[in_box].min()), float(t[in_box].max())],
        "chosen_by_gp_ucb": chosen,
        "initial_mean_scales": [
            float(np.mean(list(r["morph"].values()))) for r in designs_seen.records
        ],
        "initial_returns": [r["eval_return"] for r in designs_seen.records],
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "diagonal.json").write_text(json.dumps(result, indent=1) + "\n")
    plot(result, args.figure)
    loop.close()
    print(f"wrote {args.out / 'diagonal.json'} and {args.figure} ({wall:.0f} s of training)")


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = np.array(result["scales"])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
    ax.plot(s, result["q1"], color="C0", label="plain: Q1 (what GP-UCB maximises)")
    ax.plot(s, result["q2"], color="C0", ls=":", lw=1, label="Q2 (the twin)")
    ax.plot(s, result["twin_lcb"], color="C3", label="twin-lcb guard: min(Q1, Q2)")
    span = result["trust_region_diagonal"]
    if span is not None:
        ax.axvspan(*span, color="C2", alpha=0.15, label="trust-region guard's box")
    for x in result["initial_mean_scales"]:
        ax.axvline(x, color="k", lw=0.8, alpha=0.4)
    ax.set_xlabel("scale of every limb (grey: the initial designs' mean scales)")
    ax.set_ylabel("surrogate score")
    ax.set_title("along the diagonal", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    t = np.array(result["line_t"])
    bx.plot(t, result["line_q1"], color="C0", label="plain: Q1")
    bx.plot(t, result["line_twin_lcb"], color="C3", label="twin-lcb: min(Q1, Q2)")
    bx.axvspan(*result["line_in_trust_region"], color="C2", alpha=0.15, label="trust-region box")
    bx.set_xlabel("from the best initial design (0) to the all-max corner (1)")
    bx.set_title("towards the corner", fontsize=10)
    lines = [
        f"{g}: mean scale {c['mean_scale']:.2f}, {100 * c['at_a_bound']:.0f} % at a bound, "
        f"{c['distance_to_data']:.2f} from the data"
        for g, c in result["chosen_by_gp_ucb"].items()
    ]
    bx.text(0.02, 0.02, "GP-UCB's choice:\n" + "\n".join(lines), transform=bx.transAxes, fontsize=6)
    bx.legend(fontsize=7, loc="upper left")
    fig.suptitle(
        "C2Ant-v0 surrogate after the 5 initial designs (a short run, seed 0)", fontsize=11
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
