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
from c2algos.codesign.guard import TrustRegion, lcb_objective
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
    args = parser.parse_args()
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
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(s, result["q1"], color="C0", label="plain: Q1 (what GP-UCB maximises)")
    ax.plot(s, result["q2"], color="C0", ls=":", lw=1, label="Q2 (the twin)")
    ax.plot(s, result["twin_lcb"], color="C3", label="twin-lcb guard: min(Q1, Q2)")
    span = result["trust_region_diagonal"]
    if span is not None:
        ax.axvspan(*span, color="C2", alpha=0.15, label="trust-region guard's box (diagonal)")
    for x in result["initial_mean_scales"]:
        ax.axvline(x, color="k", lw=0.8, alpha=0.5)
    for key, color in (("q1", "C0"), ("twin_lcb", "C3")):
        i = int(np.argmax(result[key]))
        ax.plot(s[i], result[key][i], "o", color=color)
    ax.set_xlabel("scale of every limb (the diagonal; grey: the initial designs' mean scales)")
    ax.set_ylabel("surrogate score")
    ax.set_title("C2Ant-v0 surrogate after the initial designs (a short run, seed 0)")
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
