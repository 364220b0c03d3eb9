"""Exit codes of every ``youbot-logs`` command."""

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_DIFF = 3
"""``replay --fail-on-diff``: the replay differs from the log."""
EXIT_LOST = 3
"""``recover``: something was (or may have been) lost."""
EXIT_INTERRUPTED = 130
"""Ctrl-C (SIGINT); SIGTERM and SIGHUP end a command with 128 + their number
(:func:`signal_exit`)."""


def signal_exit(signum: int) -> int:
    """The exit code of a command that signal ``signum`` stopped: 128 + its number."""
    return 128 + int(signum)


__all__ = [
    "EXIT_DIFF",
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "EXIT_LOST",
    "EXIT_OK",
    "EXIT_USAGE",
    "signal_exit",
]
