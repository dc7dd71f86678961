"""Record parity: do the records a run writes stay the same across a code change?

A refactor or a speed-up must not change what a run computes. This script runs one tiny
``c2 run`` of every registered method (C2HalfCheetah-v0, seed 0, the smoke profile cut to a
few hundred steps, with the surrogate probe on) plus ``c2`` on C2Ant-v0 and C2Quadruped-v0,
and compares what each writes (the design, episode and probe tables of the run directory; timings
aside) with a committed reference::

    python benchmarks/record_parity.py --write   # make the reference (before a change)
    python benchmarks/record_parity.py           # compare with it (after), exit 1 on a change

Floating-point sums depend on the CPU's kernels (AVX2, AVX-512, AMX), so a reference holds
only for the kind of CPU that wrote it: each is kept under
``benchmarks/results/record_parity/CPU_KEY/`` (see :func:`cpu_key`), and a comparison on a CPU
without a reference says so and writes one with ``--write``. ``tests/test_record_parity.py``
runs the comparison where a reference for this CPU exists.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from c2algos.codesign.records import TIMING_KEYS
from c2bench.rundir import RunDirectory

REFERENCE_ROOT = Path(__file__).parent / "results" / "record_parity"
_LAYOUT = RunDirectory(".")
# The tables a run writes (their names are the run directory's).
RECORD_FILES = tuple(p.name for p in (_LAYOUT.designs, _LAYOUT.episodes, _LAYOUT.probe))
OVERRIDES = {
    "episode_length": 40,
    "design_iterations": 3,
    "n_initial_designs": 2,
    "initial_episodes": 2,
    "episodes_per_design": 2,
    "pop_warmup_episodes": 1,
    "net_arch": [16, 16],
    "batch_size": 16,
    "ind_updates_per_episode": 8,
    "pop_updates_per_episode": 8,
    "search_random_steps": 3,
    "search_bo_steps": 2,
    "surrogate_states": 4,
    "eval_episodes": 1,
    "probe_designs": 2,
    "pso_particles": 8,
    "pso_iterations": 3,
}


def cases() -> list[tuple[str, str]]:
    """``(env_id, method)`` of every run the parity check makes."""
    from c2algos.codesign import METHODS

    return [("C2HalfCheetah-v0", m) for m in sorted(METHODS)] + [
        ("C2Ant-v0", "c2"),
        ("C2Quadruped-v0", "c2"),
    ]


def cpu_key() -> str:
    """A short name for this kind of CPU: its model and a hash of its SIMD extensions (they
    choose the floating-point kernels; a reference made on another key is not comparable)."""
    description = cpu_description()
    model = description.splitlines()[0]
    slug = "-".join(model.lower().split())[:24]
    return f"{slug}-{hashlib.sha256(description.encode()).hexdigest()[:8]}"


def cpu_description() -> str:
    """This CPU's model name and its SIMD flags (``avx*``, ``amx*``, ``fma``), one line each."""
    info = Path("/proc/cpuinfo").read_text().splitlines()
    model = next((line.split(":", 1)[1].strip() for line in info if "model name" in line), "?")
    flags = next((line.split(":", 1)[1].split() for line in info if line.startswith("flags")), [])
    simd = sorted(f for f in flags if f.startswith(("avx", "amx", "fma")))
    return f"{model}\n{' '.join(simd)}\n"


def normalised(name: str, text: str) -> str:
    """A record file's text without what differs between two runs of the same code."""
    if name == _LAYOUT.episodes.name:
        return text
    rows = [json.loads(line) for line in text.splitlines()]
    for row in rows:
        for key in TIMING_KEYS:
            row.pop(key, None)
    return "".join(json.dumps(row, sort_keys=True) + "\n" for row in rows)


def run_case(env_id: str, method: str, out: Path) -> dict[str, str]:
    """One tiny run through the real command line; its normalised record files."""
    command = [sys.executable, "-m", "c2bench.cli", "run", "--env", env_id, "--method", method]
    command += ["--profile", "smoke", "--seed", "0", "--out", str(out), "--no-progress"]
    for key, value in OVERRIDES.items():
        command += ["--override", f"{key}={json.dumps(value)}"]
    subprocess.run(command, check=True, capture_output=True, text=True)
    return {
        name: normalised(name, (out / name).read_text())
        for name in RECORD_FILES
        if (out / name).exists()
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="write this CPU's reference")
    parser.add_argument("--only", nargs="*", help="methods to run (default: all)")
    args = parser.parse_args(argv)
    reference = REFERENCE_ROOT / cpu_key()
    if not args.write and not reference.exists():
        print(f"no reference for this CPU ({reference}); make one with --write")
        return 2
    changed = []
    with tempfile.TemporaryDirectory() as tmp:
        for env_id, method in cases():
            if args.only and method not in args.only:
                continue
            case = f"{env_id}/{method}"
            records = run_case(env_id, method, Path(tmp) / case)
            folder = reference / case
            if args.write:
                folder.mkdir(parents=True, exist_ok=True)
                for name, text in records.items():
                    (folder / name).write_text(text)
                print(f"{case}: written")
                continue
            saved = {p.name: p.read_text() for p in folder.glob("*") if p.name in RECORD_FILES}
            same = saved == records
            changed += [] if same else [case]
            print(f"{case}: {'same' if same else 'CHANGED'}")
    if args.write:
        (reference / "cpu.txt").write_text(cpu_description())
    print(f"{len(changed)} changed" if changed else "all records the same")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
