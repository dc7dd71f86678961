"""The exit statuses of the ``c2`` command: one source for ``c2 run``, ``c2 bench`` and the
sweep runner, which reads its runs' statuses."""

EXIT_OK = 0
EXIT_FAILED = 1  # c2 bench run: some runs failed
EXIT_INPUT = 2  # bad input (argument, config, run directory): nothing was started
EXIT_LOCKED = 3  # another process holds the run directory
EXIT_INTERRUPTED = 130  # stopped by a signal after a checkpoint: resumable

__all__ = ["EXIT_FAILED", "EXIT_INPUT", "EXIT_INTERRUPTED", "EXIT_LOCKED", "EXIT_OK"]
