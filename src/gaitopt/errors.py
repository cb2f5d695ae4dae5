"""Exceptions that the CLI turns into one clear line and an exit code."""
from __future__ import annotations

MAX_SHOWN = 60       # characters of a user's value quoted in a message
MAX_MESSAGE = 600    # a message is one line of at most this many characters


def show(value) -> str:
    """``repr(value)``, cut to MAX_SHOWN characters: a 100 MB value is not echoed whole."""
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else text[:MAX_SHOWN - 14] + f"... ({len(text)} chars)"


def one_line(text: str) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 3] + "..."


class GaitoptError(Exception):
    """Base class of every error gaitopt raises on purpose."""


class ConfigError(GaitoptError, ValueError):
    """Bad input: names the field and what is allowed (CLI exit code 2)."""

    def __init__(self, field: str, message: str):
        self.field = one_line(field)
        self.message = one_line(message)
        super().__init__(f"{self.field}: {self.message}")
