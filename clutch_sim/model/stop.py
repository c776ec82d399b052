"""Why a plant cannot go on."""


class PlantStop(Exception):
    """The plant cannot take another step: its state left the limits, or a table was queried
    outside its range with extrapolation 'error'. The message says which and why."""


class StateLimitError(PlantStop):
    """A shaft speed or the clutch temperature beyond its limits.* parameter, or not finite."""
