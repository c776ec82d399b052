"""The one check every controller settings class makes of its numbers."""

import math
from dataclasses import fields


def check_settings(settings, positive: tuple[str, ...] = (),
                   names: tuple[str, ...] | None = None) -> None:
    """Each of `names` (every field by default) finite and >= 0, those in `positive` above
    0; ValueError naming the first that is not."""
    for name in names if names is not None else [item.name for item in fields(settings)]:
        value = getattr(settings, name)
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} = {value}: must be finite and >= 0")
    for name in positive:
        if getattr(settings, name) == 0.0:
            raise ValueError(f"{name} = 0.0: must be positive")
