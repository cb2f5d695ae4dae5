"""Exceptions that the CLI turns into one clear line and an exit code."""


class GaitoptError(Exception):
    """Base class of every error gaitopt raises on purpose."""


class ConfigError(GaitoptError, ValueError):
    """Bad input: names the field and what is allowed (CLI exit code 2)."""

    def __init__(self, field: str, message: str):
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")
