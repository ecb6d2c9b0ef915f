"""Exceptions shared across the package."""


class CablefxError(Exception):
    """Base class of every error cablefx raises on purpose."""


class ConfigError(CablefxError, ValueError):
    """A configuration value is invalid; the message names the field and the problem."""


class SimulationError(CablefxError, RuntimeError):
    """The physics went unstable or did not converge."""


class DataError(CablefxError, ValueError):
    """A data set or an array handed to cablefx is malformed."""
