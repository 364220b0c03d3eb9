"""Terminal output: one message is one line, never folded by rich.

Errors go through :func:`youbot_logs.cli.main` (plain ``print``). Warnings, notes and the
"wrote ..." lines of every command go through :func:`say` / :func:`warn`: printed with
``soft_wrap`` and without markup or highlighting, so a long path stays on one logical line (the
terminal may wrap it visually; ``grep`` and a test see one line).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console


def say(console: Console, text: str, style: str | None = None) -> None:
    """Print ``text`` as one line (no markup, no highlighting, no folding)."""
    console.print(text, style=style, soft_wrap=True, markup=False, highlight=False)


def warn(console: Console, text: str) -> None:
    """A warning: one yellow line."""
    say(console, text, style="yellow")


def human_size(n: int) -> str:
    """``512 B``, ``3.4 KiB``, ``12.0 MiB``, ``1.2 GiB`` (binary units, as ``info`` shows)."""
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1024
    return f"{n} B"  # pragma: no cover


__all__ = ["human_size", "say", "warn"]
