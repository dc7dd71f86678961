"""What a run shows while it runs: after every design iteration, its figures and its
co-design scalars.

:func:`after_design` is called by :meth:`c2bench.run.CoDesignRun.on_design` once the
iteration's record is saved and checkpointed. It redraws ``eval_return.png`` and ``beta.png``
(:mod:`c2bench.run_plots`) and ``designs.png``, the designs over the iterations, and logs the
iteration's scalars with an SB3 logger in ``logs/session-K/codesign/`` (``progress.csv``, and
TensorBoard event files when ``tensorboard`` is installed: ``pip install
"c2-codesign[tensorboard]"``, then ``tensorboard --logdir RUN/logs``), one step per design
iteration:

==============================  ===========================================================
scalar                          value
==============================  ===========================================================
``codesign/eval_return``        the design's evaluation return (the individual policy)
``codesign/eval_return_pop``    the population policy's, where it is evaluated
``codesign/surrogate``          the design's surrogate score (searched designs only)
``codesign/beta``               the adaptive BC weight after the iteration's last episode
``codesign/search_s``           seconds of surrogate and design search
``codesign/wall_time_s``        seconds of the whole iteration
``codesign/env_steps``          training env steps so far
``design/NAME``                 each design parameter
==============================  ===========================================================

A failure here (a full disk, a broken matplotlib) is a warning: it never stops the run, whose
records are already safe.
"""

from __future__ import annotations

import math
import warnings
import weakref
from pathlib import Path
from typing import Any

from c2algos.codesign.records import DesignRecord
from c2bench.run_plots import plot_beta, plot_design_history, plot_designs

DESIGN_PLOT = "designs.png"  # beside eval_return.png in the run directory
_LOGGERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def design_scalars(record: dict[str, Any], beta: float | None) -> dict[str, float]:
    """The scalars of one design record (see the module docstring's table); missing or
    non-finite values are left out."""
    values = {
        "codesign/eval_return": record.get("eval_return"),
        "codesign/eval_return_pop": record.get("eval_return_population"),
        "codesign/surrogate": record.get("surrogate"),
        "codesign/beta": beta,
        "codesign/search_s": (record.get("timing_s") or {}).get("surrogate_and_search"),
        "codesign/wall_time_s": record.get("wall_time_s"),
        "codesign/env_steps": record.get("env_steps"),
        **{f"design/{name}": value for name, value in (record.get("morph") or {}).items()},
    }
    return {
        key: float(value)
        for key, value in values.items()
        if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    }


def _logger(run: Any):
    """The run's co-design logger (one per run object and launch), or ``None`` without logs."""
    if run not in _LOGGERS:
        from c2algos.codesign.trainer import make_logger

        folder = run.codesign.trainer.individual_logger.get_dir()
        session = None if folder is None else Path(folder).parent
        if session is None or run.dir.logs.resolve() not in session.resolve().parents:
            session = None  # the loop writes no logs (SB3 would pick a temp folder)
        _LOGGERS[run] = None if session is None else make_logger(session / "codesign")
        if _LOGGERS[run] is not None:
            weakref.finalize(run, _LOGGERS[run].close)
    return _LOGGERS[run]


def after_design(run: Any, record: DesignRecord) -> None:
    """Redraw the run's figures and log ``record``'s scalars (``run``: a
    :class:`~c2bench.run.CoDesignRun` whose ``record`` was just saved)."""
    try:
        directory = run.dir
        records, episodes = directory.read_designs(), directory.read_episodes()
        title = f"{run.config.method} on {run.config.env_id}"
        plot_designs(records, directory.plot, title=title)
        plot_beta(episodes, directory.beta_plot, title=title)
        plot_design_history(
            records, directory.root / DESIGN_PLOT, bounds=getattr(run, "bounds", None), title=title
        )
        mine = [row for row in episodes if row.iteration == record.iteration]
        beta = mine[-1].beta if mine else None
        logger = _logger(run)
        if logger is not None:
            for key, value in design_scalars(record, beta).items():
                logger.record(key, value)
            logger.dump(step=record.iteration)
    except Exception as err:  # noqa: BLE001 - the run goes on; its records are saved
        warnings.warn(
            f"{run.dir.root}: the live plots or scalars of iteration {record.get('iteration')} "
            f"failed ({type(err).__name__}: {err}); the run goes on",
            RuntimeWarning,
            stacklevel=2,
        )
