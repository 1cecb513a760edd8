"""Errors debond raises: few classes, each a built-in's subclass (STYLE §5.9)."""


class ParameterError(ValueError):
    """A parameter outside its allowed range; the message names both."""


class InstabilityError(RuntimeError):
    """The integration became unstable (time step above critical, non-finite state)."""


class StateError(RuntimeError):
    """A state or file that cannot be used as asked (wrong shape, incompatible resume)."""


class OutputError(OSError):
    """An output location that cannot be written."""
