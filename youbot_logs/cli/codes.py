"""Exit codes of every ``youbot-logs`` command."""

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_DIFF = 3
"""``replay --fail-on-diff``: the replay differs from the log."""
EXIT_LOST = 3
"""``recover``: something was (or may have been) lost."""
EXIT_INTERRUPTED = 130

__all__ = ["EXIT_DIFF", "EXIT_ERROR", "EXIT_INTERRUPTED", "EXIT_LOST", "EXIT_OK", "EXIT_USAGE"]
