"""``--metrics OUT.parquet|OUT.csv``: a replay's per-instant table there, its per-plan table
beside it, each written beside its name and renamed into place."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from youbot_logs.errors import LogError
from youbot_logs.outputs import staged, write_fault

if TYPE_CHECKING:
    import pandas as pd

    from youbot_logs.replay.engine import ReplayResult


def metrics_paths(target: Path) -> list[Path]:
    """``--metrics OUT.parquet``: the per-instant table there, the per-plan one beside it
    (``OUT_plans.parquet``); a LogError unless the name ends in .parquet or .csv."""
    if target.suffix.lower() not in (".parquet", ".csv"):
        raise LogError(f"--metrics {target}: the file name must end in .parquet or .csv")
    return [target, target.with_name(f"{target.stem}_plans{target.suffix}")]


def write_metrics(result: ReplayResult, target: Path) -> list[Path]:
    """The per-instant table at ``target`` and the per-plan table beside it
    (``NAME_plans.EXT``)."""
    return write_tables(result.maps, result.plans, target)


def write_tables(maps: pd.DataFrame, plans: pd.DataFrame, target: Path) -> list[Path]:
    """``maps`` at ``target`` (``.parquet`` or ``.csv``) and ``plans`` at ``NAME_plans.EXT``,
    each written beside its name and renamed into place (nothing partial on failure)."""
    paths = metrics_paths(target)
    csv = target.suffix.lower() == ".csv"
    with staged(paths) as tmps:
        for df, tmp, path in zip((maps, plans), tmps, paths, strict=True):
            try:
                if csv:
                    df.to_csv(tmp, index=False)
                else:
                    df.to_parquet(tmp, index=False)
            except OSError as exc:
                raise write_fault(path, exc) from None
    return paths


__all__ = ["metrics_paths", "write_metrics", "write_tables"]
