"""Benchmark: how accurate the pose must be for the map's false-free and coverage targets.

The logs of a run of ``bench/explore.py`` (``--keep DIR``) are re-mapped at their logged truth
pose plus a synthetic error of known size. For each ``--ape A`` (metres), a copy of each log
whose ``/ground_truth/pose`` is the truth plus a first-order Gauss–Markov error:
``e[k] = phi e[k-1] + sqrt(1 - phi^2) w[k]``, ``phi = exp(-dt / tau)``. In x and y, ``w`` has
the standard deviation ``A / sqrt(2)``, so that the x-y error's RMS (the APE, as evo defines
it) is ``A``; in yaw, ``--yaw-per-m`` times ``A`` (default 0.7 rad per metre: the realistic
EKF's 1.0 cm and 7 mrad). The correlation time is ``--tau`` (default 1.5 s: where the
autocorrelation of the EKF's x and y errors falls to 1/e, 1.2–1.65 s on the house, office:3
and maze:2). ``w`` comes from one fixed generator (``--seed``), restarted for every log. Then
``youbot-logs replay COPY --set localization.kind=truth``: the scans mapped at that pose. With
``--offset H`` the same again with ``--set mapping.hit_offset_m=H``.

The named baseline, in the same run: ``A = 0``, the truth itself. The first row of the table
gives the logs as recorded (their own estimate: with ``--preset best`` in a realistic world,
the EKF).

Per setting: the injected error's x-y RMS over each log (the APE of the copy's pose);
false-free (range, mean, floors ≤ 1 %); coverage (lowest, floors < 99 %); floors meeting both
targets. Each floor's figures are in the JSON. In the table, ``+A mm`` is the truth plus that
error, ``hH`` the hits placed ``H`` mm further (negative: nearer); false-free, coverage and
accuracy (the lowest) in %.

Run: ``python bench/pose_error.py DIR [--ape A ...] [--offset H ...] [--jobs N] [--out
PATH]``. DIR holds ``*.mcap`` logs with ``/ground_truth/pose``, for instance ``python
bench/explore.py --stacks best --no-seed --no-replay --set world.profile=realistic --keep DIR``.
Prints a table and writes JSON (default ``bench/results/pose_error.json``) and the table as
Markdown beside it.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import platform
import signal
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from run import cpu_model  # noqa: E402  (bench/run.py, beside this script)

from youbot_logs import pmath  # noqa: E402
from youbot_logs.frames import quaternion_to_yaw  # noqa: E402
from youbot_logs.localization.trajectory import trajectory_error  # noqa: E402
from youbot_logs.log import cdr  # noqa: E402
from youbot_logs.log.reader import LogReader  # noqa: E402
from youbot_logs.log.recover import copy_records  # noqa: E402
from youbot_logs.log.writer import LogWriter  # noqa: E402
from youbot_logs.rng import standard_normal  # noqa: E402

TRUTH_TOPIC = "/ground_truth/pose"
POSE_TOPIC = "/pose"
FALSE_FREE_TARGET = 0.01
COVERAGE_TARGET = 0.99
FIGURES = ("coverage", "accuracy", "false_free", "false_free_solid")


def perturbed_copy(
    src: Path, dst: Path, ape: float, yaw_per_m: float, tau: float, seed: int
) -> tuple[float, float]:
    """Write ``dst``: ``src`` with its truth pose plus the Gauss–Markov error (module
    docstring), every other message, metadata record and attachment unchanged. Returns the
    error's x-y RMS over the truth messages, and the APE RMSE of the logged ``/pose`` against
    the original truth (the estimate as recorded)."""
    rng = np.random.default_rng(seed)
    scale = np.array([ape / math.sqrt(2.0), ape / math.sqrt(2.0), yaw_per_m * ape])
    last_ns: int | None = None
    sq = 0.0
    n = 0
    logged: dict[int, tuple[float, float, float]] = {}
    truth: dict[int, tuple[float, float, float]] = {}
    with LogReader(src) as reader, LogWriter(dst) as writer:
        defs = reader.channel_definitions()
        copy_records(reader, writer)
        for raw in reader.iter_raw(on_damage="raise"):
            if raw.topic == POSE_TOPIC:
                logged[raw.log_time_ns] = _xy_yaw(raw.data)
            elif raw.topic == TRUTH_TOPIC:
                truth[raw.log_time_ns] = _xy_yaw(raw.data)
            if raw.topic == TRUTH_TOPIC and ape > 0.0:
                w = standard_normal(rng, 3) * scale
                if last_ns is None:
                    e = w
                else:
                    phi = pmath.exp(-((raw.log_time_ns - last_ns) * 1e-9) / tau)
                    e = phi * e + math.sqrt(1.0 - phi * phi) * w
                last_ns = raw.log_time_ns
                x, y, yaw = truth[raw.log_time_ns]
                data = cdr.pose_stamped_planar(
                    raw.log_time_ns, "world", x + float(e[0]), y + float(e[1]), yaw + float(e[2])
                )
                raw = replace(raw, data=data)
                sq += float(e[0] * e[0] + e[1] * e[1])
                n += 1
            writer.write_raw(raw, *defs[raw.topic])
    both = sorted(set(logged) & set(truth))
    recorded = trajectory_error([logged[t] for t in both], [truth[t] for t in both]).ape_rmse_m
    return (math.sqrt(sq / n) if n else 0.0), recorded


def _xy_yaw(data: bytes) -> tuple[float, float, float]:
    x, y, qx, qy, qz, qw = cdr.pose_stamped_values(data)
    return x, y, quaternion_to_yaw(qx, qy, qz, qw)


def _worker_init() -> None:
    """A worker leaves Ctrl-C to the parent, which stops the pool (and every worker) at once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _on_sigterm(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def _one(job: tuple[str, float, float | None, float, float, int, str]) -> dict[str, Any]:
    """One log at one setting: the perturbed copy, its replay at the copy's truth pose."""
    from youbot_logs.replay.run import replay_file

    log, ape_m, offset, yaw_per_m, tau, seed, tmp = job
    src = Path(log)
    overrides = ["localization.kind=truth"]
    if offset is not None:
        overrides.append(f"mapping.hit_offset_m={offset}")
    copy = Path(tmp) / f"{src.stem}_{ape_m}_{offset}.mcap"
    try:
        ape, recorded = perturbed_copy(src, copy, ape_m, yaw_per_m, tau, seed)
        s = replay_file(copy, overrides, background=False).summary.as_dict()
    finally:
        copy.unlink(missing_ok=True)
    row: dict[str, Any] = {"log": src.name, "ape_set_m": ape_m, "offset_m": offset, "ape_m": ape}
    row.update({k: s[f"{k}_replayed"] for k in FIGURES})
    row.update({f"{k}_recorded": s[f"{k}_logged"] for k in FIGURES})
    row["ape_recorded_m"] = recorded
    return row


def _summary(rows: list[dict[str, Any]], suffix: str = "") -> dict[str, Any]:
    ff = [r[f"false_free{suffix}"] for r in rows]
    cov = [r[f"coverage{suffix}"] for r in rows]
    ape = [r["ape_recorded_m" if suffix else "ape_m"] for r in rows]
    return {
        "floors": len(rows),
        "ape_m": [min(ape), max(ape)],
        "false_free": [min(ff), max(ff)],
        "false_free_mean": sum(ff) / len(ff),
        "false_free_met": sum(f <= FALSE_FREE_TARGET for f in ff),
        "coverage_min": min(cov),
        "coverage_below": sum(c < COVERAGE_TARGET for c in cov),
        "accuracy_min": min(r[f"accuracy{suffix}"] for r in rows),
        "both_met": sum(
            f <= FALSE_FREE_TARGET and c >= COVERAGE_TARGET for f, c in zip(ff, cov, strict=True)
        ),
    }


def _pct(v: float) -> str:
    return f"{100 * v:.2f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("logs", type=Path, help="folder of logs (bench/explore.py --keep DIR)")
    ap.add_argument("--ape", type=float, nargs="+", default=[0.0, 0.0025, 0.005, 0.01])
    ap.add_argument("--offset", type=float, nargs="*", default=[], help="hit offsets, m")
    ap.add_argument("--tau", type=float, default=1.5, help="correlation time, s")
    ap.add_argument("--yaw-per-m", type=float, default=0.7, help="yaw error per x-y error")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "pose_error.json")
    args = ap.parse_args(argv)
    logs = sorted(str(p) for p in args.logs.glob("*.mcap"))
    if not logs:
        print(f"pose_error: {args.logs}: no .mcap logs", file=sys.stderr)
        return 1
    if not args.tau > 0 or any(not a >= 0 for a in args.ape):
        print("pose_error: --tau must be positive and --ape non-negative", file=sys.stderr)
        return 1
    settings: list[tuple[float, float | None]] = [(a, None) for a in args.ape]
    settings += [(a, h) for h in args.offset for a in args.ape]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        jobs = [
            (log, s, h, args.yaw_per_m, args.tau, args.seed, tmp)
            for s, h in settings
            for log in logs
        ]
        # SIGTERM as Ctrl-C: leaving the pool's block terminates its workers, which would
        # otherwise outlive a killed parent and fail on its closed pipes
        signal.signal(signal.SIGTERM, _on_sigterm)
        try:
            ctx = mp.get_context("spawn")
            with ctx.Pool(max(1, args.jobs), initializer=_worker_init) as pool:
                rows = pool.map(_one, jobs, chunksize=1)
        except KeyboardInterrupt:
            print("pose_error: interrupted; nothing written", file=sys.stderr)
            return 130
    wall = time.perf_counter() - t0
    groups: list[dict[str, Any]] = []
    s0, h0 = settings[0]
    first = [r for r in rows if r["ape_set_m"] == s0 and r["offset_m"] == h0]
    groups.append({"setting": "recorded", "ape_set_m": None, "offset_m": None}
                  | _summary(first, "_recorded"))  # fmt: skip
    for a, h in settings:
        sel = [r for r in rows if r["ape_set_m"] == a and r["offset_m"] == h]
        name = f"+{1000 * a:g} mm" if a else "truth"
        if h is not None:
            name += f" h{1000 * h:+g}"
        groups.append({"setting": name, "ape_set_m": a, "offset_m": h} | _summary(sel))
    table = Table(
        title=f"pose error and the map: {len(logs)} logs, tau {args.tau:g} s, in %",
        box=box.SIMPLE,
        padding=(0, 1),
        pad_edge=False,
    )
    cols = ("pose", "APE mm", "false-free", "mean", "≤1", "cov min", "<99", "acc", "both")
    # ≤1: floors with false-free ≤ 1 %; <99: floors covered below 99 %; both: floors meeting both
    for c in cols:
        table.add_column(c, justify="left" if c == "pose" else "right", no_wrap=True)
    md = ["| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    for g in groups:
        a0, a1 = g["ape_m"]
        f0, f1 = g["false_free"]
        cells = [
            g["setting"],
            f"{1000 * a0:.1f}–{1000 * a1:.1f}",
            f"{100 * f0:.2f}–{100 * f1:.2f}",
            _pct(g["false_free_mean"]),
            str(g["false_free_met"]),
            _pct(g["coverage_min"]),
            str(g["coverage_below"]),
            _pct(g["accuracy_min"]),
            str(g["both_met"]),
        ]
        table.add_row(*cells)
        md.append("| " + " | ".join(cells) + " |")
    Console().print(table)
    out = {
        "benchmark": "pose_error",
        "logs": [Path(p).name for p in logs],
        "tau_s": args.tau,
        "yaw_per_m": args.yaw_per_m,
        "seed": args.seed,
        "targets": {"false_free": FALSE_FREE_TARGET, "coverage": COVERAGE_TARGET},
        "machine": {"python": platform.python_version(), "cpu": cpu_model()},
        "wall_time_s": wall,
        "groups": groups,
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    args.out.with_suffix(".md").write_text("\n".join(md) + "\n", encoding="utf-8")
    print(f"wrote {args.out} and its .md table ({wall:.0f} s wall, {args.jobs} jobs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
