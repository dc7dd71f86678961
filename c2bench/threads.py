"""The torch thread policy of a run: one intra-op thread unless asked for more.

The networks of a co-design run are small (a few hundred units a layer), so on a CPU torch's
default of one thread per core spends more time handing work between threads than computing:
the algorithms guide's first block took 200 s with the default and 31 s with one thread on
2 cores. ``c2 run --threads N`` (default 1) sets the count for its process;
:func:`c2bench.run_codesign` (``threads=1``) follows the same policy through
:func:`torch_threads`, which gives the caller's count back afterwards, so a script that calls
``run_codesign`` keeps its own.

The count also decides a run's floating-point sums: the run directory records the count a run
starts with (:meth:`c2bench.RunDirectory.torch_threads`), and a resume under the same count
reproduces an uninterrupted run exactly.

========  ===============================================================
threads   torch's intra-op threads inside the block
========  ===============================================================
``1``     one (the default of ``c2 run`` and ``run_codesign``)
``N``     ``N`` (an integer >= 1)
``None``  unchanged: whatever the caller set (``torch.set_num_threads``)
========  ===============================================================
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

# c2 run's --threads default and run_codesign's threads default.
DEFAULT_TORCH_THREADS = 1


def check_threads(threads: int | None) -> int | None:
    """``threads`` if it is ``None`` or an integer >= 1, else a ``ValueError`` naming it."""
    if threads is not None and (
        isinstance(threads, bool) or not isinstance(threads, int) or threads < 1
    ):
        raise ValueError(f"threads = {threads!r} must be an integer >= 1 or None")
    return threads


@contextmanager
def torch_threads(threads: int | None = DEFAULT_TORCH_THREADS) -> Iterator[int]:
    """Run the block with ``threads`` torch intra-op threads (``None``: as they are), then
    restore the count the caller had; yields the count in force inside the block."""
    import torch

    check_threads(threads)
    previous = torch.get_num_threads()
    if threads is not None and threads != previous:
        torch.set_num_threads(threads)
    try:
        yield torch.get_num_threads()
    finally:
        if torch.get_num_threads() != previous:
            torch.set_num_threads(previous)
