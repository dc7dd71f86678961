"""``c2``'s start: SIGINT or SIGTERM while ``c2`` is still importing torch, SB3 and the rest
prints one line and exits :data:`~c2bench.exit_codes.EXIT_INTERRUPTED` (130), not a
``KeyboardInterrupt`` traceback (:func:`import_quietly`).

Nothing has been written then, so the handler ends the process at once. Used by the ``c2``
console script (:mod:`c2bench.console`) and by ``python -m c2bench.cli`` (how a sweep starts
its runs). This module imports only the standard library and :mod:`c2bench.exit_codes`, and
``import c2bench`` itself imports nothing heavy, so the handler is in place before they load.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys

from c2bench.exit_codes import EXIT_INTERRUPTED

# What every command's parser imports (its help lists the methods, profiles and config keys).
STARTUP_MODULES = ("c2algos.codesign", "c2bench.profiles", "c2bench.leaderboard.cli")


def _interrupted_while_starting(signum: int, frame: object) -> None:
    name = signal.Signals(signum).name
    sys.stderr.write(f"\nc2: interrupted ({name}) while starting; nothing was run\n")
    sys.stderr.flush()
    # Not SystemExit: raised inside a half-done import, the interpreter's shutdown could still
    # print another module's error. No file is open for writing and no lock is held yet.
    os._exit(EXIT_INTERRUPTED)


def import_quietly(modules: tuple[str, ...] = STARTUP_MODULES) -> None:
    """Import ``modules`` with SIGINT and SIGTERM ending the process in one line (exit 130);
    the previous handlers are restored after."""
    signals = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, _interrupted_while_starting) for s in signals}
    try:
        for module in modules:
            importlib.import_module(module)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
