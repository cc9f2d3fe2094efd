"""Errors a user can cause and read. The CLI prints any `CaveswarmError` as one line, exit 2."""


class CaveswarmError(Exception):
    """Base of every error caveswarm raises on purpose."""


class ConfigError(CaveswarmError, ValueError):
    """A configuration value is out of its allowed range.

    The message names the field, the value given and what is allowed, e.g.
    ``cave.width_m = -1.0: must be >= 0.9 (robot diameter plus clearance)``.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: {allowed}")


class BackendWarning(UserWarning):
    """A fast native backend (embree) is missing and a slow fallback is in use."""
