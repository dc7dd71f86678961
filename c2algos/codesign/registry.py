"""What every registry of the co-design package does when a spec is added to it.

Methods (:data:`~c2algos.codesign.METHODS`), design searches (``SEARCHES``) and Optuna
samplers (``SAMPLERS``) are dicts of frozen specs keyed by their ``name``; each module's
``register_*`` function is this one with its registry and its kind of spec.
"""

from __future__ import annotations

from typing import Protocol, TypeVar


class _Named(Protocol):
    name: str


Spec = TypeVar("Spec", bound=_Named)


def register(registry: dict[str, Spec], spec: Spec, kind: str, overwrite: bool) -> Spec:
    """Add ``spec`` to ``registry`` under its name and return it.

    Raises:
        ValueError: when the name is taken (by a ``kind``) and ``overwrite`` is false.
    """
    if spec.name in registry and not overwrite:
        raise ValueError(f"{kind} {spec.name!r} is already registered")
    registry[spec.name] = spec
    return spec
