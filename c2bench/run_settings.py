"""A run as the application launches it: the algorithm's config and the app's labels.

:class:`~c2algos.codesign.RunConfig` holds what the algorithms read. Where its values came from
(the profile's name) and the profile's free-text description are the application's business:
reports group runs by profile and show its description, the algorithms never read either. A
run directory's ``config.json`` holds both, in one flat mapping (the labels beside the config's
fields, as every version has saved it), so :meth:`RunSettings.from_saved` reads a config of any
version.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from c2algos.codesign.config import RunConfig

# The keys of a saved config.json that are the app's, not RunConfig fields.
LABEL_KEYS = ("profile", "description")
# The label of a RunConfig given without a profile (built directly, or by resolve_config).
UNPROFILED = "custom"


@dataclass(frozen=True)
class RunSettings:
    """A :class:`~c2algos.codesign.RunConfig` with the name and description of its profile.

    Args:
        config: what the algorithms read.
        profile: name of the profile the values came from (a shipped one or a file's stem).
        description: the profile's free text, shown in reports.
    """

    config: RunConfig
    profile: str = UNPROFILED
    description: str = ""

    def __post_init__(self) -> None:
        for key in LABEL_KEYS:
            value = getattr(self, key)
            if not isinstance(value, str):
                raise ValueError(f"{key} = {value!r} must be a string")

    @classmethod
    def of(cls, config: RunConfig | RunSettings) -> RunSettings:
        """``config`` itself, or a bare config labelled :data:`UNPROFILED`."""
        return config if isinstance(config, RunSettings) else cls(config)

    def to_dict(self) -> dict[str, Any]:
        """The run directory's ``config.json``: the config's fields and the labels."""
        return {**self.config.to_dict(), "profile": self.profile, "description": self.description}

    @classmethod
    def from_saved(cls, values: dict[str, Any]) -> RunSettings:
        """The settings of a saved ``config.json`` (any version: see
        :meth:`RunConfig.from_saved`). A config saved without labels reads as
        :data:`UNPROFILED`."""
        fields = {k: v for k, v in values.items() if k not in LABEL_KEYS}
        labels = {k: values[k] for k in LABEL_KEYS if k in values}
        return cls(RunConfig.from_saved(fields), **labels)
