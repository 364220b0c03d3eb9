"""Benchmark: exploration by scene family and stack, the seed stack as baseline in the same run.

Every session is a real recording (``recorder.session.Session``: pybullet, the whole stack, the
MCAP log) of ``--duration`` sim seconds on ``office:N``, ``maze:N``, ``warehouse:N`` (N from
``--n``) and the TRS house, once with the seed stack (the defaults) and once with each other
stack (``--stacks``, default ``best``: ``--preset best``). Sessions run in parallel worker
processes (``--jobs``, default: the machine's cores), longest first.

Per session: coverage of the reachable free area at 300 / 600 / 900 s (a session that ended
earlier keeps its final value), the sim time to 95 % and 99 %, distance driven, plans ok /
failed, collisions, map accuracy and false-free rate of the final map (against the ground truth,
docs/design.md §6), the APE of the pose the stack used against the logged truth (translation
RMSE and max, yaw RMSE; ``APE cm`` in the table: the RMSE), the end reason, the real-time
factor (sim time / wall time of the session, measured inside its worker; on a shared machine it
depends on the other load), and for every stack but the seed a replay of its log with the
logged configuration, which must differ in nothing (``replay``: cells changed at worst, plans
changed).

Run: ``python bench/explore.py`` (``--families``, ``--n 0-4``, ``--no-house``, ``--duration``,
``--jobs``, ``--stacks``, ``--keep DIR`` to keep the logs, ``--out``). ``--set KEY=VALUE``
(repeatable) changes a key for every stack, e.g. a noise model or a world profile;
``--noise`` runs under the URG-04LX range noise and a 3 cm / 0.01 rad GPS (:data:`NOISE_SETS`,
before any ``--set``; results in ``bench/results/explore_noise.json`` by default). Under
noise a session that ends ``explored`` below the coverage target fails ``explored_early``.
Prints one table per family and writes JSON (default ``bench/results/explore.json``) and the
table as Markdown beside it.
Targets (the better stack): >= 99 % within 900 s on every floor (the house within 150 s), no
collision, accuracy >= 99 %, false-free <= 1 % (each row also gives ``false_free_solid``:
the same against the wall cells that obstacles fill by at least 10 %,
:func:`~youbot_logs.sim.groundtruth.solid_truth`, which leaves out the cells a wall face
only clips; the target is on ``false_free``), never ``no_target``, APE RMSE <= 3 cm with
``localization.kind=scan_match``; >= 20x real time on the house, >= 10x on a 40 m floor.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import platform
import sys
import tempfile
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

# `python bench/explore.py` puts bench/ first on sys.path, where bench/replay.py would shadow the
# replay package (workers start with the same path)
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

CHECKPOINTS = (300.0, 600.0, 900.0)
THRESHOLDS = (0.95, 0.99)
TARGETS = {
    "coverage": 0.99,
    "accuracy": 0.99,
    "false_free": 0.01,
    "house_s": 150.0,
    "ape_scan_match_m": 0.03,
}


NOISE_SETS = ("sensor.noise=true", "gps.noise_xy=0.03", "gps.noise_yaw=0.01")
"""``--noise``: the URG-04LX range noise and a 3 cm / 0.01 rad GPS."""


def stack_config(name: str, sets: tuple[str, ...] = ()) -> Any:
    """The configuration of stack ``name`` (a preset; ``seed`` the defaults) with the ``--set``
    overrides (the same for every stack), resolved as ``record --preset NAME --set ...``
    resolves it: the preset's values for the scanner and world the overrides set."""
    from youbot_logs.recorder.record import resolve_config

    return resolve_config(name, overrides=sets)


def run_one(
    scene_spec: str,
    stack: str,
    duration: float,
    out_dir: str,
    replay: bool,
    sets: tuple[str, ...] = (),
) -> dict:
    """One session in this (worker) process; its figures as a JSON-able dict."""
    import numpy as np

    from youbot_logs import metrics
    from youbot_logs.recorder.session import Progress, Session
    from youbot_logs.sim.groundtruth import ground_truth, reachable_free, solid_cells
    from youbot_logs.sim.scenes import load_scene

    cfg = stack_config(stack, sets)
    scene = load_scene(scene_spec)
    path = Path(out_dir) / f"{scene_spec.replace(':', '_')}_{stack}.mcap"
    series: list[tuple[float, float]] = []

    def progress(p: Progress) -> None:
        series.append((p.sim_time, p.coverage))

    session = Session(
        scene=scene,
        cfg=cfg,
        out_path=path,
        seed=0,
        duration=duration,
        scene_spec=scene_spec,
        preset="" if stack == "seed" else stack,
        progress=progress,
    )
    t0 = time.perf_counter()
    summary = session.run()
    wall = time.perf_counter() - t0
    series.append((summary.sim_time, summary.coverage))
    grid = session.final_map
    assert grid is not None
    occ = ground_truth(scene, grid.spec)
    cell = grid.spec.gps_to_cell(np.array(scene.start[:2]))
    reach = reachable_free(occ, (int(cell[0]), int(cell[1])))
    cls = grid.classes()
    row: dict[str, Any] = {
        "scene": scene_spec,
        "stack": stack,
        "reason": summary.reason,
        "sim_time": summary.sim_time,
        "wall_time": wall,
        "rtf": summary.sim_time / wall if wall > 0 else math.inf,
        "coverage": metrics.coverage(cls, reach),
        "accuracy": metrics.accuracy(cls, occ),
        "false_free": metrics.false_free_rate(cls, occ),
        "false_free_solid": metrics.false_free_rate(cls, occ & solid_cells(scene, grid.spec)),
        "distance": summary.distance,
        "plans_ok": summary.plans_ok,
        "plans_failed": summary.plans_failed,
        "collisions": summary.collisions,
        "targets": summary.targets,
        "scans": summary.scans,
        "file_size": summary.file_size,
        "log": str(path),
    }
    row["localization"] = cfg.localization.kind
    row.update(_trajectory(path))
    for t in CHECKPOINTS:
        row[f"cov_{int(t)}"] = max((c for s, c in series if s <= t + 1e-9), default=0.0)
    for th in THRESHOLDS:
        hit = [s for s, c in series if c >= th]
        row[f"t{round(th * 100)}"] = hit[0] if hit else None
    if replay and stack != "seed":
        try:
            from youbot_logs.replay.run import replay_file

            rep = replay_file(path).summary
            row["replay_cells_changed_max"] = rep.cells_changed_max
            row["replay_plans_changed"] = rep.plans_changed
            row["replay_plans_compared"] = rep.plans_compared
            row["replay_unresolved"] = rep.unresolved
        except Exception:  # a failed replay is a finding, not a lost session
            row["replay_error"] = traceback.format_exc(limit=3)
    return row


def _trajectory(log: Path) -> dict[str, float]:
    """APE of the pose the stack used (``/pose``) against the truth (``/ground_truth/pose``),
    step by step (evo's definitions, youbot_logs.localization.trajectory): translation RMSE and
    max, yaw RMSE, in the JSON as ``ape_*``; none when the log has no truth."""
    from youbot_logs.localization.trajectory import trajectory_error
    from youbot_logs.log.reader import LogReader

    with LogReader(log) as r:
        rows: dict[str, list[Any]] = {"/pose": [], "/ground_truth/pose": []}
        for row in r.iter_rows(list(rows)):
            rows[row[0]].append(row)
        est, truth = rows["/pose"], rows["/ground_truth/pose"]
        if not truth or [x[1] for x in est] != [x[1] for x in truth]:
            return {}
        e = trajectory_error(r.pose_array(est), r.pose_array(truth))
    return {
        "ape_rmse_m": e.ape_rmse_m,
        "ape_max_m": e.ape_max_m,
        "ape_yaw_rmse_rad": e.ape_yaw_rmse_rad,
    }


def _fmt_ape(r: dict) -> str:
    return f"{100.0 * r['ape_rmse_m']:.2f}" if "ape_rmse_m" in r else "-"


def _parse_n(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-", 1)
        return list(range(int(a), int(b) + 1))
    return [int(v) for v in text.split(",") if v.strip()]


def _fmt_t(v: float | None) -> str:
    return "-" if v is None else f"{v:.0f}"


def render(rows: list[dict], console: Console) -> None:
    """One table per family (and the house): a row per scene and stack."""
    families: dict[str, list[dict]] = {}
    for r in rows:
        families.setdefault(r["scene"].split(":")[0], []).append(r)
    for fam, items in families.items():
        t = Table(title=f"{fam}", title_justify="left")
        for col in (
            "scene",
            "stack",
            "cov300",
            "cov600",
            "cov900",
            "t95",
            "t99",
            "dist",
            "plans",
            "col",
            "acc",
            "ff",
            "ff solid",
            "ape cm",
            "end",
            "rtf",
            "replay",
        ):
            t.add_column(col, justify="left" if col in ("scene", "stack", "end") else "right")
        for r in sorted(items, key=lambda r: (r["scene"], r["stack"] != "seed", r["stack"])):
            rep = "error" if "replay_error" in r else "-"
            if "replay_cells_changed_max" in r:
                ok = r["replay_cells_changed_max"] == 0 and r["replay_plans_changed"] == 0
                worst = f"{r['replay_cells_changed_max']}/{r['replay_plans_changed']}"
                rep = "0 diff" if ok else worst
            t.add_row(
                r["scene"],
                r["stack"],
                f"{r['cov_300']:.2%}",
                f"{r['cov_600']:.2%}",
                f"{r['cov_900']:.2%}",
                _fmt_t(r["t95"]),
                _fmt_t(r["t99"]),
                f"{r['distance']:.0f}",
                f"{r['plans_ok']}/{r['plans_failed']}",
                str(r["collisions"]),
                f"{r['accuracy']:.2%}",
                f"{r['false_free']:.2%}",
                f"{r['false_free_solid']:.2%}",
                _fmt_ape(r),
                r["reason"],
                f"{r['rtf']:.1f}",
                rep,
            )
        console.print(t)


def markdown(rows: list[dict]) -> str:
    """The table as Markdown: a row per scene and stack (what the README quotes)."""
    head = (
        "| scene | stack | cov 300 s | 600 s | 900 s | t95 s | t99 s | dist m | plans ok/failed "
        "| coll. | accuracy | false-free | solid | APE cm | end | RTF | replay |"
    )
    out = [head, "|" + " --- |" * 17]
    for r in sorted(rows, key=lambda r: (r["scene"], r["stack"] != "seed", r["stack"])):
        rep = "-"
        if "replay_error" in r:
            rep = "error"
        elif "replay_cells_changed_max" in r:
            ok = r["replay_cells_changed_max"] == 0 and r["replay_plans_changed"] == 0
            rep = "0 diff" if ok else "differs"
        out.append(
            f"| {r['scene']} | {r['stack']} | {r['cov_300']:.2%} | {r['cov_600']:.2%} | "
            f"{r['cov_900']:.2%} | {_fmt_t(r['t95'])} | {_fmt_t(r['t99'])} | "
            f"{r['distance']:.0f} | {r['plans_ok']}/{r['plans_failed']} | {r['collisions']} | "
            f"{r['accuracy']:.2%} | {r['false_free']:.2%} | {r['false_free_solid']:.2%} | "
            f"{_fmt_ape(r)} | {r['reason']} | "
            f"{r['rtf']:.1f} | "
            f"{rep} |"
        )
    return "\n".join(out).replace("%", " %") + "\n"


def verdict(rows: list[dict]) -> dict[str, Any]:
    """Which done-when targets the non-seed stacks meet (per target: the failing sessions)."""
    better = [r for r in rows if r["stack"] != "seed"]
    fail: dict[str, list[str]] = {
        k: []
        for k in (
            "coverage",
            "time",
            "collisions",
            "accuracy",
            "false_free",
            "end",
            "explored_early",
            "replay",
            "ape_scan_match",
        )
    }
    for r in better:
        name = f"{r['scene']}/{r['stack']}"
        if r["cov_900"] < TARGETS["coverage"]:
            fail["coverage"].append(name)
        if r["scene"] == "house" and (r["t99"] is None or r["t99"] > TARGETS["house_s"]):
            fail["time"].append(name)
        if r["collisions"]:
            fail["collisions"].append(name)
        if r["accuracy"] < TARGETS["accuracy"]:
            fail["accuracy"].append(name)
        if r["false_free"] > TARGETS["false_free"]:
            fail["false_free"].append(name)
        if r["reason"] not in ("explored", "duration"):
            fail["end"].append(name)
        if r["reason"] == "explored" and r["coverage"] < TARGETS["coverage"]:
            fail["explored_early"].append(name)
        if (
            r.get("replay_cells_changed_max", 0)
            or r.get("replay_plans_changed", 0)
            or "replay_error" in r
        ):
            fail["replay"].append(name)
        if (
            r.get("localization") == "scan_match"
            and r.get("ape_rmse_m", 0.0) > TARGETS["ape_scan_match_m"]
        ):
            fail["ape_scan_match"].append(name)
    return fail


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="office,maze,warehouse")
    ap.add_argument("--n", default="0-4", help="scene numbers: 0-4 or 0,2,3")
    ap.add_argument("--no-house", action="store_true", help="leave the TRS house out")
    ap.add_argument("--duration", type=float, default=900.0)
    ap.add_argument("--stacks", default="best", help="stacks beside the seed (presets)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--keep", default=None, metavar="DIR", help="keep the logs in DIR")
    ap.add_argument("--no-replay", action="store_true", help="skip the zero-difference replays")
    ap.add_argument(
        "--no-seed",
        action="store_true",
        help="leave the seed baseline out (a check of the other stacks' targets only)",
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a key for every stack (repeatable), e.g. --set sensor.noise=true",
    )
    ap.add_argument(
        "--noise",
        action="store_true",
        help=f"under noise: --set {' --set '.join(NOISE_SETS)} (before any --set)",
    )
    ap.add_argument(
        "--out",
        default=None,
        help="JSON to write (default: bench/results/explore.json, explore_noise.json with --noise)",
    )
    args = ap.parse_args()
    sets = (*(NOISE_SETS if args.noise else ()), *args.set)
    try:
        stack_config("seed", sets)  # a bad key or value: one line, before any session starts
    except Exception as exc:
        sys.exit(f"bench/explore.py: {exc}")
    if args.out is None:
        args.out = (
            "bench/results/explore_noise.json" if args.noise else "bench/results/explore.json"
        )
    scenes = [f"{f}:{n}" for f in args.families.split(",") if f for n in _parse_n(args.n)]
    if not args.no_house:
        scenes.append("house")
    stacks = [] if args.no_seed else ["seed"]
    stacks += [s for s in args.stacks.split(",") if s and s != "seed"]
    jobs = [(sc, st) for sc in scenes for st in stacks]
    # longest first: seed sessions run the whole duration, big floors are slower
    jobs.sort(key=lambda j: (j[1] != "seed", j[0] == "house"))
    console = Console(width=170)
    tmp = None if args.keep else tempfile.TemporaryDirectory()
    out_dir = args.keep or (tmp.name if tmp else ".")
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    t0 = time.perf_counter()
    ctx = mp.get_context("spawn")
    try:
        with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=ctx) as pool:
            futures = {
                pool.submit(run_one, sc, st, args.duration, out_dir, not args.no_replay, sets): (
                    sc,
                    st,
                )
                for sc, st in jobs
            }
            for fut in as_completed(futures):
                sc, st = futures[fut]
                try:
                    r = fut.result()
                except Exception:
                    console.print(f"{sc} {st}: failed\n{traceback.format_exc(limit=3)}")
                    continue
                rows.append(r)
                console.print(
                    f"{sc:>12} {st:<5} {r['reason']:<9} {r['sim_time']:6.0f} s "
                    f"cov {r['coverage']:6.1%} col {r['collisions']} rtf {r['rtf']:5.1f}"
                )
    finally:
        if tmp is not None:
            tmp.cleanup()
    wall = time.perf_counter() - t0
    rows.sort(key=lambda r: (r["scene"], r["stack"]))
    render(rows, console)
    fails = verdict(rows)
    for key, names in fails.items():
        console.print(f"{key:>10}: {'met' if not names else 'NOT met: ' + ', '.join(names)}")
    result = {
        "benchmark": "explore",
        "duration": args.duration,
        "jobs": args.jobs,
        "wall_time_s": wall,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
        "sets": list(sets),
        "targets": TARGETS,
        "rows": rows,
        "not_met": fails,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    out.with_suffix(".md").write_text(markdown(rows))
    console.print(f"wrote {out} and its .md table ({wall:.0f} s wall, {args.jobs} jobs)")


if __name__ == "__main__":
    main()
