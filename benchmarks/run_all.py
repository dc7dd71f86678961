"""Every performance benchmark of the project, then one table of figures and ratios.

    python benchmarks/run_all.py [--quick]

Runs ``env_speed.py`` (c2envs vs Gymnasium's v5 envs), ``algo_speed.py`` (TD3BC and
AdaptiveBCTD3 vs SB3's TD3) and ``loop_speed.py`` (the co-design trainer vs two SB3 TD3s, the
Q-surrogate), each printing its own detailed table, and ends with the summary. Ratios compare
with the stock library measured in the same run, since absolute times on shared machines drift.
``--quick`` shortens every measurement (for a first look, not for figures to quote).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCHMARKS = {
    "env_speed": (
        ["--steps", "1000", "--repeats", "15"],
        ["--steps", "300", "--repeats", "3", "--resets", "30"],
    ),
    "algo_speed": ([], ["--rounds", "6"]),
    "loop_speed": ([], ["--updates", "100"]),
}


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="short measurements")
    args = parser.parse_args()
    rows = []
    for name, (full, short) in BENCHMARKS.items():
        print(f"\n=== {name} ===", flush=True)
        rows += load(name).main(short if args.quick else full)

    print("\n=== summary ===")
    width = max(len(r["benchmark"]) for r in rows)
    print(f"{'benchmark':<{width}} {'ours':>10} {'stock':>10} {'ratio':>7}  target")
    for r in rows:
        stock = f"{r['stock']:10.4g}" if r["stock"] is not None else f"{'-':>10}"
        ratio = f"{r['ratio']:7.3f}" if r["ratio"] is not None else f"{'-':>7}"
        print(f"{r['benchmark']:<{width}} {r['ours']:10.4g} {stock} {ratio}  {r['target']}")


if __name__ == "__main__":
    sys.exit(main())
