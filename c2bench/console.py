"""The ``c2`` console script (``[project.scripts]`` in ``pyproject.toml``): the heavy imports
first, under :func:`c2bench.startup.import_quietly` (a Ctrl-C then prints one line and exits
130), then :func:`c2bench.cli.main`, which stays the public entry point for ``c2`` from Python
(it installs no process-wide handler; ``c2 run`` installs its own while it runs)."""

from __future__ import annotations

import sys

from c2bench.startup import import_quietly


def main(argv: list[str] | None = None) -> int:
    """The ``c2`` command: :func:`~c2bench.startup.import_quietly`, then
    :func:`c2bench.cli.main` with ``argv`` (default: ``sys.argv[1:]``)."""
    import_quietly()
    from c2bench.cli import main as cli_main

    return cli_main(argv)


if __name__ == "__main__":
    sys.exit(main())
