"""Exceptions that carry a one-line message naming the offending parameter."""


class ConfigError(ValueError):
    """A configuration value, deployment field or command-line argument is invalid."""


class SolverError(RuntimeError):
    """A numerical solver returned a solution that failed verification."""
