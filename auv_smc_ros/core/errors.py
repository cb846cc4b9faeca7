"""Domain exceptions of the core."""


class ConfigError(ValueError):
    """
    A parameter, scenario or file value is invalid.

    The message names the field and the offending value (and the file when there is one).
    """


class ScenarioNotFoundError(ConfigError, FileNotFoundError):
    """A scenario name or path does not resolve to a file."""
