"""A run as the application launches it: the algorithm's config and the app's labels.

:class:`~c2algos.codesign.RunConfig` holds what the algorithms read. Where its values came from
(the profile's name) and the profile's free-text description are the application's business:
reports group runs by profile and show its description, the algorithms never read either. A
run directory's ``config.json`` holds both, in one flat mapping (the labels beside the config's
fields, as every version has saved it), so :meth:`RunSettings.from_saved` reads a config of any
version.

One label says what ran where the config alone would not: ``precision_effective``, the
precision the networks run in when it differs from the requested ``precision`` (bf16 asked
for on a device without bf16 runs in fp32: :func:`c2algos.precision.effective_precision`).
It is worked out on the machine that starts the run, saved beside ``precision`` and read back
as saved; a run that ran as asked has no such key.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from c2algos.codesign.config import RunConfig

# The keys of a saved config.json that are the app's, not RunConfig fields.
LABEL_KEYS = ("profile", "description", "precision_effective")
# The label of a RunConfig given without a profile (built directly, or by resolve_config).
UNPROFILED = "custom"


@dataclass(frozen=True)
class RunSettings:
    """A :class:`~c2algos.codesign.RunConfig` with the name and description of its profile.

    Args:
        config: what the algorithms read.
        profile: name of the profile the values came from (a shipped one or a file's stem).
        description: the profile's free text, shown in reports.
        precision_effective: the precision the run's networks ran in, as saved; ``None``
            (not saved yet): worked out on this machine by :meth:`to_dict`.
    """

    config: RunConfig
    profile: str = UNPROFILED
    description: str = ""
    precision_effective: str | None = None

    def __post_init__(self) -> None:
        for key in LABEL_KEYS:
            value = getattr(self, key)
            if not isinstance(value, str) and not (key == "precision_effective" and value is None):
                raise ValueError(f"{key} = {value!r} must be a string")

    def effective_precision(self) -> str:
        """The precision the networks run in: as saved, else what this machine runs."""
        from c2algos.precision import effective_precision

        if self.precision_effective is not None:
            return self.precision_effective
        return effective_precision(self.config.precision, self.config.device)

    @classmethod
    def of(cls, config: RunConfig | RunSettings) -> RunSettings:
        """``config`` itself, or a bare config labelled :data:`UNPROFILED`."""
        return config if isinstance(config, RunSettings) else cls(config)

    def to_dict(self) -> dict[str, Any]:
        """The run directory's ``config.json``: the config's fields and the labels
        (``precision_effective`` only where it differs from ``precision``)."""
        values = {**self.config.to_dict(), "profile": self.profile, "description": self.description}
        effective = self.effective_precision()
        if effective != self.config.precision:
            values["precision_effective"] = effective
        return values

    @classmethod
    def from_saved(cls, values: dict[str, Any]) -> RunSettings:
        """The settings of a saved ``config.json`` (any version: see
        :meth:`RunConfig.from_saved`). A config saved without labels reads as
        :data:`UNPROFILED`."""
        fields = {k: v for k, v in values.items() if k not in LABEL_KEYS}
        labels = {k: values[k] for k in LABEL_KEYS if k in values}
        return cls(RunConfig.from_saved(fields), **labels)
