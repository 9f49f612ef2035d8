"""Errors that commands and nodes report as one clear sentence."""


class ConfigError(ValueError):
    """A parameter, topic list or argument is unusable."""


class BagError(RuntimeError):
    """A bag cannot be written, read or repaired."""
