"""``campaign --plot``: coverage per strategy over a record campaign, and a replay campaign's
figures against each grid key (matplotlib, PNG or SVG)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from youbot_logs.compare import figures_of
from youbot_logs.replay.display.compare_plot import check_plot_path, log_colour, pyplot, save_figure


def plot_record_campaign(sessions: Any, path: str | os.PathLike[str]) -> Path:
    """Coverage vs sim time per strategy: the median over the strategy's sessions (all scenes and
    seeds) and the band between the lowest and highest; beside it, the end coverage of each."""
    out = Path(path)
    check_plot_path(out)
    figures = figures_of(list(sessions["path"]))
    plt = pyplot()
    fig, (ax, ax_end) = plt.subplots(
        1, 2, figsize=(11, 4.8), constrained_layout=True, gridspec_kw={"width_ratios": [2.2, 1]}
    )
    t_max = max((float(f.curves.t[-1]) for f in figures if f.curves.t.size), default=1.0)
    grid_t = np.linspace(0.0, t_max, 301)
    strategies = list(dict.fromkeys(str(f.strategy) for f in figures))
    for k, strategy in enumerate(strategies):
        mine = [f for f in figures if str(f.strategy) == strategy and f.curves.t.size]
        if not mine:
            continue
        # Coverage is a step function of the logged map instants: the last value at or before t.
        rows = []
        for f in mine:
            idx = np.searchsorted(f.curves.t, grid_t, side="right") - 1
            vals = np.where(idx >= 0, f.curves.coverage[np.clip(idx, 0, None)], np.nan)
            vals = np.where(grid_t <= f.curves.t[-1], vals, np.nan)
            rows.append(vals)
        arr = 100.0 * np.asarray(rows)
        colour = log_colour(k)
        with np.errstate(all="ignore"):
            med = np.nanmedian(arr, axis=0)
            lo, hi = np.nanmin(arr, axis=0), np.nanmax(arr, axis=0)
        ax.plot(grid_t, med, color=colour, lw=2, label=f"{strategy} (median of {len(mine)})")
        ax.fill_between(grid_t, lo, hi, color=colour, alpha=0.18, lw=0)
        ends = [100.0 * float(f.coverage_end) for f in mine]
        ax_end.scatter(np.full(len(ends), k), ends, color=colour, s=28, zorder=3)
    ax.set(
        title="Coverage per strategy (band: lowest to highest session)",
        xlabel="sim time (s)",
        ylabel="coverage (%)",
        xlim=(0, t_max),
        ylim=(0, 101),
    )
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", frameon=False)
    ax_end.set(title="Coverage at the end, per session", ylabel="coverage (%)", ylim=(0, 101))
    ax_end.set_xticks(range(len(strategies)), strategies)
    ax_end.set_xlim(-0.6, len(strategies) - 0.4)
    ax_end.grid(True, axis="y", alpha=0.3)
    save_figure(fig, out)
    return out


REPLAY_FIGURES: tuple[tuple[str, str], ...] = (
    ("false_free_replayed", "false-free rate at the end (replayed)"),
    ("cells_changed_max", "cells changed (max over the session)"),
    ("plans_changed", "plans changed"),
)
_PERCENT = frozenset({"false_free_replayed"})
"""Figures that are shares: drawn in %, as ``compare`` prints them."""


def plot_replay_campaign(
    replays: Any, grid: Sequence[tuple[str, Sequence[str]]], path: str | os.PathLike[str]
) -> Path:
    """One column per grid key, one row per figure: each log's value at each grid value (the
    other keys at their first value), so a figure's response to one parameter reads at once."""
    out = Path(path)
    check_plot_path(out)
    save_figure(replay_campaign_figure(replays, grid), out)
    return out


def replay_campaign_figure(replays: Any, grid: Sequence[tuple[str, Sequence[str]]]) -> Any:
    """The figure :func:`plot_replay_campaign` writes: shares in %, counts on whole-number
    ticks."""
    from matplotlib.ticker import MaxNLocator, PercentFormatter

    plt = pyplot()
    keys = [k for k, _ in grid] or ["(logged)"]
    fig, axes = plt.subplots(
        len(REPLAY_FIGURES),
        len(keys),
        figsize=(4.2 * len(keys) + 1, 8),
        squeeze=False,
        constrained_layout=True,
    )
    logs = list(dict.fromkeys(str(x) for x in replays["log"]))
    for j, key in enumerate(keys):
        values = list(next((v for k, v in grid if k == key), ("logged",)))
        sel = replays
        for other, vals in grid:
            if other != key:
                sel = sel[sel[other].astype(str) == str(vals[0])]
        for i, (col, title) in enumerate(REPLAY_FIGURES):
            ax = axes[i][j]
            scale = 100.0 if col in _PERCENT else 1.0
            for k, log in enumerate(logs):
                part = sel[sel["log"].astype(str) == log]
                if key in part:
                    order = [values.index(str(v)) for v in part[key].astype(str)]
                    xs = np.asarray(order, dtype=float)
                else:
                    xs = np.zeros(len(part))
                ys = (
                    scale * part[col].astype(float).to_numpy()
                    if col in part
                    else np.full(len(part), np.nan)
                )
                srt = np.argsort(xs)
                ax.plot(
                    xs[srt],
                    ys[srt],
                    marker="o",
                    color=log_colour(k),
                    label=log if i == 0 and j == 0 else None,
                )
            ax.set_xticks(range(len(values)), values)
            if col in _PERCENT:
                ax.yaxis.set_major_formatter(PercentFormatter(xmax=100.0, symbol=" %"))
            else:
                ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set(
                title=title if j == 0 else None,
                xlabel=key if i == len(REPLAY_FIGURES) - 1 else None,
            )
            ax.grid(True, alpha=0.3)
    if logs:
        fig.legend(loc="outside lower center", ncol=min(len(logs), 5), frameon=False)
    return fig


__all__ = [
    "REPLAY_FIGURES",
    "plot_record_campaign",
    "plot_replay_campaign",
    "replay_campaign_figure",
]
