"""Localization benchmark: what a correlative scan match costs per scan, against inserting the
same scan into the map (the named baseline, measured in the same run), on the reference
recording (tests/data/house_seed0_10s.mcap).

For each map resolution: a map made of the recording's first 40 scans at their logged poses;
then every later scan, from a prior displaced by up to 15 cm and 0.08 rad (a fixed generator),
is matched back (``localization.match``), and the same scan is inserted into a copy of the map
(``OccupancyGrid.insert_scan``). The look-up table is rebuilt once per match, as a matcher that
follows a growing map would. Reported: median milliseconds of each, their ratio, and the error
of the matched pose against the logged one.

Run: ``python bench/localization.py [--repeats N]``; writes ``bench/results/localization.json``.

``--sessions``: the stack's localization in closed loop instead. For each ``localization.kind``
(gps, ekf, scan_match) a real recording of the house (``Session``: pybullet, the stack, the log)
under ``--world`` (default ``realistic``) for ``--duration`` sim seconds (default 120), seed 0,
``--preset`` (default the seed stack): its real-time factor (sim time / wall time, in process,
after an unmeasured 2 s warm-up of the same kind) and its trajectory error against
``/ground_truth/pose`` (evo's APE and RPE over 1 m, from the replay, which also checks that the
log replays with zero difference). Then the replay of the ``gps`` log with
``--set localization.kind=scan_match``: its scans per second end to end (the named baseline: the
same log's replay with its own configuration) and the APE it would have had. Writes
``bench/results/localization_sessions.json`` (``--preset best`` or another world:
``localization_sessions_PRESET_WORLD.json``). With ``--repeats N`` the kinds are recorded N times
each, alternately, and the fastest run of each is kept (a busy machine's figures scatter).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_scan_match import ANGLES, MAPPED, POSES, RANGE_MAX, RANGES, _hits  # noqa: E402

from youbot_logs.config import Config, MappingConfig  # noqa: E402
from youbot_logs.frames import GridSpec, wrap_angle  # noqa: E402
from youbot_logs.localization import MatchWindow, lookup_table, match  # noqa: E402
from youbot_logs.mapping import OccupancyGrid  # noqa: E402


def run(cells_per_m: int, repeats: int) -> dict[str, Any]:
    x0, y0, _ = POSES[0]
    spec = GridSpec((x0, y0), 30.0, cells_per_m)
    cfg = MappingConfig(size_m=30.0, cells_per_m=cells_per_m, p_free=0.4, p_occ=0.9)
    grid = OccupancyGrid(cfg, spec)
    for pose, r in zip(POSES[:MAPPED], RANGES[:MAPPED], strict=True):
        grid.insert_scan(pose, r, ANGLES, RANGE_MAX)
    window = MatchWindow(xy_m=0.2, yaw_rad=0.1, step_m=0.05, step_rad=0.02, levels=3)
    rng = np.random.default_rng(2)
    t_match, t_table, t_insert, err_xy, err_yaw = [], [], [], [], []
    match(lookup_table(grid.classes(), spec), _hits(RANGES[MAPPED]), POSES[MAPPED], window)
    for pose, r in zip(POSES[MAPPED:], RANGES[MAPPED:], strict=True):
        x, y, yaw = pose
        prior = (
            x + rng.uniform(-0.15, 0.15),
            y + rng.uniform(-0.15, 0.15),
            yaw + rng.uniform(-0.08, 0.08),
        )
        pts = _hits(r)
        for _ in range(repeats):
            t0 = time.perf_counter()
            table = lookup_table(grid.classes(), spec)
            t1 = time.perf_counter()
            m = match(table, pts, prior, window)
            t2 = time.perf_counter()
            g = grid.copy()
            t3 = time.perf_counter()
            g.insert_scan(pose, r, ANGLES, RANGE_MAX)
            t4 = time.perf_counter()
            t_table.append(t1 - t0)
            t_match.append(t2 - t1)
            t_insert.append(t4 - t3)
        err_xy.append(float(np.hypot(m.x - x, m.y - y)))
        err_yaw.append(abs(wrap_angle(m.yaw - yaw)))
    ms = {
        k: 1e3 * statistics.median(v)
        for k, v in (("table", t_table), ("match", t_match), ("insert", t_insert))
    }
    return {
        "cells_per_m": cells_per_m,
        "scans": len(err_xy),
        "table_ms": ms["table"],
        "match_ms": ms["match"],
        "insert_ms": ms["insert"],
        "match_over_insert": (ms["table"] + ms["match"]) / ms["insert"],
        "err_xy_max_m": max(err_xy),
        "err_xy_mean_m": statistics.fmean(err_xy),
        "err_yaw_max_rad": max(err_yaw),
    }


KINDS = ("gps", "ekf", "scan_match")


def sessions(
    world: str, duration: float, preset: str, folder: Path, repeats: int = 1
) -> dict[str, Any]:
    """The closed-loop figures of every kind (``--sessions``)."""
    from youbot_logs.recorder.record import resolve_config
    from youbot_logs.recorder.session import Session
    from youbot_logs.replay.run import replay_file
    from youbot_logs.sim import load_scene

    scene = load_scene("house")
    base = resolve_config(preset, world=world)  # as record --preset P --world W resolves it
    rows = []
    logs: dict[str, Path] = {}
    walls: dict[str, list[float]] = {k: [] for k in KINDS}
    done: dict[str, Any] = {}
    for kind in KINDS:
        cfg = base.with_values({"world.profile": world, "localization.kind": kind})
        Session(scene, cfg, folder / f"warm_{kind}.mcap", duration=2.0).run()
    for _ in range(repeats):  # the kinds alternate; the fastest run of each is kept
        for kind in KINDS:
            cfg = base.with_values({"world.profile": world, "localization.kind": kind})
            out = folder / f"{kind}.mcap"
            t0 = time.perf_counter()
            done[kind] = Session(scene, cfg, out, duration=duration).run()
            walls[kind].append(time.perf_counter() - t0)
            logs[kind] = out
    for kind in KINDS:
        summ, wall = done[kind], min(walls[kind])
        rep = replay_file(logs[kind]).summary
        rows.append(
            {
                "kind": kind,
                "sim_time_s": summ.sim_time,
                "wall_s": wall,
                "real_time_factor": summ.sim_time / wall,
                "coverage": summ.coverage,
                "collisions": summ.collisions,
                "file_size": summ.file_size,
                "walls_s": walls[kind],
                "replay_exact": not rep.differs,
                "accuracy": rep.accuracy_logged,
                "false_free": rep.false_free_logged,
                "ape_rmse_m": rep.ape_rmse_m_logged,
                "ape_max_m": rep.ape_max_m_logged,
                "ape_yaw_rmse_rad": rep.ape_yaw_rmse_rad_logged,
                "rpe_rmse_m": rep.rpe_rmse_m_logged,
                "rpe_yaw_rmse_rad": rep.rpe_yaw_rmse_rad_logged,
            }
        )
    cost = localizer_cost(logs["gps"], base.with_values({"world.profile": world}))
    timings = {}
    for name, sets in (("own", []), ("scan_match", ["localization.kind=scan_match"])):
        t0 = time.perf_counter()
        res = replay_file(logs["gps"], sets)
        timings[name] = (time.perf_counter() - t0, res.summary)
    own_s, _ = timings["own"]
    sm_s, sm = timings["scan_match"]
    replay = {
        "log": "gps",
        "scans": sm.scans,
        "own_config_scans_per_s": sm.scans / own_s,
        "scan_match_scans_per_s": sm.scans / sm_s,
        "ape_rmse_m_logged": sm.ape_rmse_m_logged,
        "ape_rmse_m_replayed": sm.ape_rmse_m_replayed,
        "accuracy_logged": sm.accuracy_logged,
        "accuracy_replayed": sm.accuracy_replayed,
        "coverage_logged": sm.coverage_logged,
        "coverage_replayed": sm.coverage_replayed,
    }
    return {
        "localizer_cost": cost,
        "world": world,
        "duration": duration,
        "preset": preset,
        "repeats": repeats,
        "rows": rows,
        "replay": replay,
        "load_average": list(os.getloadavg()),
    }


def localizer_cost(log: Path, cfg: Config) -> dict[str, float]:
    """Milliseconds per scan of each kind's localizer alone on ``log``'s inputs (/odom, /gps,
    /scan), against inserting the same scans into the map (the baseline, same run)."""
    from youbot_logs import pmath, stack
    from youbot_logs.frames import canonical_yaw
    from youbot_logs.log.reader import LogReader
    from youbot_logs.sim import noise

    steps: dict[int, dict[str, Any]] = {}
    with LogReader(log) as r:
        for topic, t, rec in r.iter_messages(["/odom", "/gps", "/scan"]):
            st = steps.setdefault(t, {})
            if topic == "/scan":
                st["scan"] = np.asarray(rec.ranges, dtype=np.float64)
                geo = (rec.angle_min, rec.angle_increment, rec.ranges.size)
            else:
                st[topic] = rec.pose.pose.xy_yaw()
    angles = stack.scan_angles(*geo)
    sn, cs = pmath.sincos_array(angles)
    ts = sorted(steps)
    out: dict[str, float] = {}
    scans = sum(1 for t in ts if "scan" in steps[t])
    for kind in KINDS:
        c = cfg.with_values({"localization.kind": kind})
        loc = noise.localizer_for(c, c, stack.grid_spec(c, steps[ts[0]]["/gps"]))
        t0 = time.perf_counter()
        for t in ts:
            st = steps[t]
            loc.step(st["/odom"], st.get("/gps"))
            if "scan" in st:
                loc.correct(st["scan"], cs, sn)
                x, y, yaw = loc.pose
                loc.add_scan((x, y, canonical_yaw(yaw)), st["scan"], cs, sn)
        out[f"{kind}_ms_per_scan"] = 1e3 * (time.perf_counter() - t0) / scans
    grid = stack.new_map(cfg, steps[ts[0]]["/gps"])
    t0 = time.perf_counter()
    for t in ts:
        st = steps[t]
        if "scan" in st:
            stack.insert(grid, st["/gps"] if "/gps" in st else st["/odom"], st["scan"], angles, 5.0)
    out["insert_ms_per_scan"] = 1e3 * (time.perf_counter() - t0) / scans
    out["scans"] = float(scans)
    return out


def print_sessions(report: dict[str, Any]) -> None:
    head = (
        f"{'kind':>10} {'x real time':>11} {'APE cm':>7} {'max cm':>7} {'yaw mrad':>8} "
        f"{'RPE cm':>7} {'coverage':>8} {'accuracy':>8} {'exact':>5}"
    )
    print(f"world {report['world']}, {report['preset']} stack, {report['duration']:g} s, house")
    print(head)
    print("-" * len(head))
    for r in report["rows"]:
        print(
            f"{r['kind']:>10} {r['real_time_factor']:>10.1f}x {100 * r['ape_rmse_m']:>7.2f} "
            f"{100 * r['ape_max_m']:>7.2f} {1e3 * r['ape_yaw_rmse_rad']:>8.1f} "
            f"{100 * r['rpe_rmse_m']:>7.2f} {100 * r['coverage']:>7.1f}% "
            f"{100 * r['accuracy']:>7.2f}% {r['replay_exact']!s:>5}"
        )
    c = report["localizer_cost"]
    print(
        f"localizer alone, ms per scan: gps {c['gps_ms_per_scan']:.3f}, ekf "
        f"{c['ekf_ms_per_scan']:.3f}, scan_match {c['scan_match_ms_per_scan']:.3f} "
        f"(inserting the scan: {c['insert_ms_per_scan']:.3f})"
    )
    rp = report["replay"]
    print(
        f"replay of the gps log with scan_match: {rp['scan_match_scans_per_s']:.0f} scans/s "
        f"(own configuration {rp['own_config_scans_per_s']:.0f}); APE "
        f"{100 * rp['ape_rmse_m_logged']:.2f} -> {100 * rp['ape_rmse_m_replayed']:.2f} cm, "
        f"accuracy {100 * rp['accuracy_logged']:.2f} -> {100 * rp['accuracy_replayed']:.2f} %"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="timings per scan (the median is kept)")
    ap.add_argument("--sessions", action="store_true", help="closed-loop sessions per kind")
    ap.add_argument("--world", default="realistic", help="--sessions: the world profile")
    ap.add_argument("--duration", type=float, default=120.0, help="--sessions: sim seconds")
    ap.add_argument("--preset", default="seed", help="--sessions: seed or best")
    ap.add_argument(
        "--out", type=Path, default=Path(__file__).parent / "results" / "localization.json"
    )
    args = ap.parse_args(argv)
    if args.sessions:
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            report = sessions(args.world, args.duration, args.preset, Path(d), args.repeats)
        report["platform"] = platform.platform()
        name = "localization_sessions.json"
        if args.world != "realistic" or args.preset != "seed":
            name = f"localization_sessions_{args.preset}_{args.world}.json"
        out = args.out.with_name(name)
        out.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        print_sessions(report)
        print(f"wrote {out}")
        return 0
    rows = [run(c, args.repeats) for c in (10, 20)]
    report = {"rows": rows, "repeats": args.repeats, "platform": platform.platform()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    head = (
        f"{'cells/m':>7} {'scans':>5} {'table ms':>8} {'match ms':>8} {'insert ms':>9} "
        f"{'ratio':>6} {'err max cm':>10} {'yaw max mrad':>12}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        print(
            f"{r['cells_per_m']:>7} {r['scans']:>5} {r['table_ms']:>8.2f} {r['match_ms']:>8.2f} "
            f"{r['insert_ms']:>9.3f} {r['match_over_insert']:>6.1f} "
            f"{100 * r['err_xy_max_m']:>10.2f} {1e3 * r['err_yaw_max_rad']:>12.2f}"
        )
    print("ratio = (table + match) / insert, the same scans in the same run")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
