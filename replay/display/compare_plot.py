"""``compare --plot``: the curves of several sessions as one figure (matplotlib, PNG or SVG).

Four panels sharing one colour per log: coverage of the reachable free area vs sim time (the
question most people ask), distance driven vs coverage (how much driving each share cost), and
below them map accuracy and false-free rate vs sim time. Legend below the panels, never over
the data; log names shortened to what tells them apart.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from youbot_logs.compare import SessionFigures, branch_point, short_names
from youbot_logs.errors import OutputError
from youbot_logs.outputs import write_fault
from youbot_logs.replay.display import palette

PLOT_SUFFIXES = (".png", ".svg")

LOG_COLOURS: tuple[str, ...] = tuple(palette.hex_rgb(c) for c in palette.LOG_COLOURS)
"""One colour per log (:data:`~youbot_logs.replay.display.palette.LOG_COLOURS`: Okabe–Ito), as
``#rrggbb``."""


def log_colour(k: int) -> str:
    """The colour of the ``k``-th log in every compare output (see
    :mod:`youbot_logs.replay.display.palette`)."""
    return palette.hex_rgb(palette.log_colour(k))


def check_plot_path(path: Path) -> None:
    """The plot's suffix must be one matplotlib writes here."""
    if path.suffix.lower() not in PLOT_SUFFIXES:
        raise OutputError(f"{path}: --plot writes .png or .svg, not {path.suffix or 'no suffix'!r}")


def pyplot() -> Any:
    """matplotlib's pyplot on the file-only Agg backend (no display needed); SVG text stays
    text (searchable, editable), not glyph outlines."""
    import matplotlib

    matplotlib.use("Agg")
    matplotlib.rcParams["svg.fonttype"] = "none"
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: Path) -> None:
    """Write ``fig`` (150 dpi for PNG) and close it; an OS error is one line naming the file,
    and what was written of it is removed."""
    try:
        fig.savefig(path, dpi=150)
    except OSError as exc:
        with contextlib.suppress(OSError):
            Path(path).unlink()
        raise write_fault(path, exc) from None
    finally:
        pyplot().close(fig)


def write_plot(figures: Sequence[SessionFigures], path: str | os.PathLike[str]) -> Path:
    """Draw the curves of ``figures`` into ``path`` (.png at 150 dpi, or .svg)."""
    plt = pyplot()
    out = Path(path)
    check_plot_path(out)
    names = short_names([f.path for f in figures])
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True)
    ax_cov, ax_dist = axes[0]
    ax_acc, ax_ff = axes[1]
    t_max = max((float(f.curves.t[-1]) for f in figures if f.curves.t.size), default=1.0)
    for k, (name, f) in enumerate(zip(names, figures, strict=True)):
        c = f.curves
        colour = log_colour(k)
        label = name if f.strategy is None else f"{name} ({f.strategy})"
        if name == f.strategy:
            label = name
        ax_cov.plot(c.t, 100.0 * c.coverage, color=colour, lw=1.8, label=label)
        ax_dist.plot(100.0 * c.coverage, c.distance, color=colour, lw=1.8)
        ax_acc.plot(c.t, 100.0 * c.accuracy, color=colour, lw=1.5)
        ax_ff.plot(c.t, 100.0 * c.false_free, color=colour, lw=1.5)
    ax_cov.set(
        title="Coverage of the reachable free area",
        xlabel="sim time (s)",
        ylabel="coverage (%)",
        xlim=(0, t_max),
        ylim=(0, 101),
    )
    ax_dist.set(
        title="Distance driven for the coverage reached",
        xlabel="coverage (%)",
        ylabel="distance (m)",
        xlim=(0, 101),
    )
    ax_acc.set(
        title="Map accuracy (known cells matching the truth)",
        xlabel="sim time (s)",
        ylabel="accuracy (%)",
        xlim=(0, t_max),
    )
    ax_ff.set(
        title="False-free rate (truth occupied, map free)",
        xlabel="sim time (s)",
        ylabel="false-free (%)",
        xlim=(0, t_max),
    )
    for ax in (ax_cov, ax_dist, ax_acc, ax_ff):
        ax.grid(True, alpha=0.3)
    at = branch_point(figures)
    if at is not None:  # a branch among the logs: its branch point on the time axes
        for ax in (ax_cov, ax_acc, ax_ff):
            ax.axvline(at, color="0.35", lw=1.0, ls="--", label=f"branch point {at:.1f} s")
    handles, labels = ax_cov.get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="outside lower center",
        ncol=min(len(labels), 4),
        frameon=False,
        fontsize=10,
    )
    save_figure(fig, out)
    return out


__all__ = [
    "LOG_COLOURS",
    "PLOT_SUFFIXES",
    "check_plot_path",
    "log_colour",
    "pyplot",
    "save_figure",
    "write_plot",
]
