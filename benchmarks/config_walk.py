"""The config's walk through the code on its way into the loop (issue 44, item 2).

A tiny smoke run of C2HalfCheetah-v0 / c2 is started by :func:`c2bench.run_codesign`, once
fresh and once resumed from a run stopped after its first design iteration, under
``sys.settrace``. Every call of a function of our packages (``c2algos``, ``c2bench``,
``c2envs``) that is handed the run's config (the :class:`~c2algos.codesign.RunConfig`, its
:class:`~c2bench.RunSettings`, or an object whose ``config`` is it, as an argument or as the
config's own ``self``) is a step of the walk, from ``run_codesign``'s entry to the loop's start
(:meth:`CoDesign.run`). Consecutive steps in one file are one *stay*; a stay in a file the walk
had already left is a *return*. Over the whole run it also counts the calls of the functions
that validate the config or derive facts from it.

    PYTHONPATH=$PWD OMP_NUM_THREADS=1 python benchmarks/config_walk.py
    PYTHONPATH=$PWD OMP_NUM_THREADS=1 python benchmarks/config_walk.py --steps   # each stay
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections import Counter
from pathlib import Path
from types import FrameType
from typing import Any

import c2bench
import c2envs  # noqa: F401  (registers the envs)
from c2bench import CoDesignRun, resolve_run, run_codesign

OVERRIDES = {
    "episode_length": 20,
    "design_iterations": 2,
    "n_initial_designs": 1,
    "initial_episodes": 1,
    "episodes_per_design": 1,
    "net_arch": [16, 16],
    "batch_size": 16,
    "ind_updates_per_episode": 2,
    "pop_updates_per_episode": 2,
    "search_random_steps": 2,
    "search_bo_steps": 1,
    "surrogate_states": 4,
    "eval_episodes": 1,
}
PACKAGES = ("c2algos", "c2bench", "c2envs")
# The functions that check a config or derive a fact from it (counted over the whole run).
COUNTED = (
    "validate",
    "check_config",
    "get_method",
    "make_env",
    "CoDesign.__init__",
    "_checked_designs",
)
ROOT = Path(c2bench.__file__).resolve().parent.parent


class Walk:
    """The ``sys.settrace`` hook: the steps of the config's walk and the counted calls."""

    def __init__(self, settings: Any) -> None:
        self.carried = (settings, settings.config)
        self.steps: list[tuple[str, str]] = []  # (file, function) in call order
        self.calls: Counter[str] = Counter()
        self.walking = True

    def _carries(self, value: Any) -> bool:
        return any(value is c or getattr(value, "config", None) is c for c in self.carried)

    def __call__(self, frame: FrameType, event: str, arg: Any) -> None:
        if event != "call":
            return None
        code = frame.f_code
        path = Path(code.co_filename)
        if not path.is_relative_to(ROOT) or path.relative_to(ROOT).parts[0] not in PACKAGES:
            return None
        name = code.co_qualname if hasattr(code, "co_qualname") else code.co_name
        if name.split(".")[-1] in COUNTED or name in COUNTED:
            self.calls[name] += 1
        if name == "CoDesign.run":
            self.walking = False
        if not self.walking:
            return None
        n_args = code.co_argcount + code.co_kwonlyargcount
        args = [frame.f_locals.get(a) for a in code.co_varnames[:n_args]]
        if code.co_varnames[:1] == ("self",):  # a method: its own object only as the config
            own, args = args[0], args[1:]
            if own is self.carried[1]:
                args.append(own)
        if any(self._carries(a) for a in args):
            self.steps.append((str(path.relative_to(ROOT)), name))
        return None


def traced(settings: Any, out_dir: Path, resume: bool) -> Walk:
    walk = Walk(settings)
    sys.settrace(walk)
    try:
        run_codesign(settings, out_dir, resume=resume, progress=False)
    finally:
        sys.settrace(None)
    return walk


def report(label: str, walk: Walk, show_steps: bool) -> None:
    stays: list[tuple[str, list[str]]] = []
    for file, function in walk.steps:
        if stays and stays[-1][0] == file:
            stays[-1][1].append(function)
        else:
            stays.append((file, [function]))
    files = {file for file, _ in stays}
    print(
        f"{label}: {len(stays)} stays in {len(files)} files, "
        f"{len(stays) - len(files)} returns to a file already left ({len(walk.steps)} calls)"
    )
    if show_steps:
        for file, functions in stays:
            print(f"    {file}: {', '.join(dict.fromkeys(functions))}")
    counted = ", ".join(f"{name} x{walk.calls[name]}" for name in sorted(walk.calls))
    print(f"  calls over the whole run: {counted}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", action="store_true", help="list the functions of each stay")
    args = parser.parse_args()
    settings = resolve_run("C2HalfCheetah-v0", "c2", "smoke", overrides=OVERRIDES)
    with tempfile.TemporaryDirectory() as tmp:
        report("fresh start", traced(settings, Path(tmp) / "fresh", False), args.steps)
        stopped = Path(tmp) / "resumed"
        CoDesignRun(settings, stopped, progress=False).run_until(1)
        report("resume", traced(settings, stopped, True), args.steps)


if __name__ == "__main__":
    main()
