"""Errors a user can cause. The CLI prints them as one line, `harness: <message>`, and exits 2."""


class HarnessError(Exception):
    """A problem with the user's input or environment, reported without a traceback."""

    exit_code = 2


class ConfigError(HarnessError):
    """A config or world file is missing, unreadable or invalid."""


class WorldBuildError(HarnessError):
    """A world cannot be built as requested (e.g. pegs that do not fit, rocks that never settle)."""
