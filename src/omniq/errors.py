"""The one exception type that the command line turns into a one-line error and exit code 2."""


class OmniqError(Exception):
    """A user-facing error: bad input, a missing or corrupt file, an unusable model."""


class ConfigError(OmniqError, ValueError):
    """A configuration object got a value it cannot hold; raised by every config's `__post_init__`."""
