"""Errors raised by the simulated world, each with a message a user can act on."""


class ArenaError(ValueError):
    """An arena definition is invalid or cannot be found."""
