"""What the design searches and the co-design history do alike with Optuna.

* :func:`quiet_optuna`: Optuna's logger at WARNING inside a block or a decorated function (no
  line per trial), and back to what it was after: calling the library configures no logging
  of the process.
* :func:`fresh_study`: a new maximising study under a name in a storage (one of that name is
  replaced), with its objective's name and user attributes, as optuna-dashboard reads them: a
  design search's saved study (``surrogate_q``) and the run's history (``eval_return``).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator, Mapping
from typing import Any

import optuna

__all__ = ["fresh_study", "quiet_optuna"]


@contextlib.contextmanager
def quiet_optuna() -> Iterator[None]:
    """Optuna's verbosity at WARNING inside the block (also a decorator: ``@quiet_optuna()``)."""
    previous = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(previous)


def fresh_study(
    storage: str | optuna.storages.BaseStorage,
    study_name: str,
    metric: str,
    user_attrs: Mapping[str, Any] | None = None,
) -> optuna.Study:
    """A new, empty maximising study ``study_name`` in ``storage``, replacing one of that name.

    Args:
        storage: an Optuna storage (URL or object).
        study_name: the study's name.
        metric: the name of its objective (``Study.set_metric_names``).
        user_attrs: the study's user attributes.
    """
    if study_name in optuna.study.get_all_study_names(storage):
        optuna.delete_study(study_name=study_name, storage=storage)
    study = optuna.create_study(study_name=study_name, storage=storage, direction="maximize")
    with warnings.catch_warnings():  # experimental in Optuna 5, and what the dashboard reads
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.set_metric_names([metric])
    for key, value in (user_attrs or {}).items():
        study.set_user_attr(key, value)
    return study
