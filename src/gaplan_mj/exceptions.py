"""Errors raised by gaplan_mj. Every error the user can cause derives from `GaplanError`."""

from __future__ import annotations


class GaplanError(Exception):
    """Root of all gaplan_mj errors."""


class ConfigError(GaplanError):
    """Bad input: a scenario, map file or override that cannot be used.

    The message is one line naming the file, the key and the value at fault, and
    what would be right. The CLI prints it and exits with code 2.
    """


class MapError(ConfigError):
    """A map file that cannot be read or makes no sense (also bad input, exit 2)."""
