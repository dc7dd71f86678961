"""The co-design history as an Optuna study, for optuna-dashboard.

Each run's ``optuna.journal`` holds, beside the per-iteration design searches, one study named
:data:`HISTORY_STUDY` with one trial per finished design iteration: the design as its params,
the evaluation return as its value (objective ``eval_return``), and the iteration, source and
surrogate prediction as user attributes; the study's user attributes name the env, method,
seed and profile. Open it with ``optuna-dashboard RUN_DIR/optuna.journal``.

The study is derived data: it is rebuilt from ``designs.jsonl`` on every resume, so a kill
between a design's record and its trial never leaves the two out of step.
"""

from __future__ import annotations

import math
from typing import Any

import optuna
from optuna.trial import TrialState

from c2algos.codesign.records import DesignRecord
from c2algos.codesign.studies import fresh_study, quiet_optuna

HISTORY_STUDY = "codesign-history"


@quiet_optuna()
def rebuild_history(
    storage: str | optuna.storages.BaseStorage,
    identity: dict[str, Any],
    bounds: dict[str, tuple[float, float]],
    records: list[DesignRecord],
) -> optuna.Study:
    """(Re)create the history study from ``records`` (the run's design records)."""
    study = fresh_study(storage, HISTORY_STUDY, "eval_return", identity)
    for record in records:
        add_design(study, bounds, record)
    return study


@quiet_optuna()
def add_design(
    study: optuna.Study, bounds: dict[str, tuple[float, float]], record: DesignRecord
) -> None:
    """One design iteration as a finished trial of the history study (a failed trial when
    its return is not finite)."""
    value = float(record.eval_return)
    study.add_trial(
        optuna.trial.create_trial(
            state=TrialState.COMPLETE if math.isfinite(value) else TrialState.FAIL,
            params=dict(record.morph),
            distributions={
                name: optuna.distributions.FloatDistribution(low, high)
                for name, (low, high) in bounds.items()
            },
            value=value if math.isfinite(value) else None,
            user_attrs={
                "iteration": record.iteration,
                "source": record.source,
                "surrogate": record.surrogate,
                "env_steps": record.env_steps,
            },
        )
    )
