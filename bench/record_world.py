"""Recording speed under the world profiles: what the realistic world and each localization
kind cost against the ideal world (the named baseline, measured in the same run).

Sessions of the seed stack (or ``--preset``) on the house, seed 0, ``--duration`` sim seconds
(default 120), in process (``Session``: pybullet, the stack, the log), each preceded once by an
unmeasured 2 s warm-up of its own configuration:

* ``ideal``: ``world.profile=ideal``, ``localization.kind=gps`` (what ``record`` does by default);
* ``gps``, ``ekf``, ``scan_match``: ``--world realistic`` (or ``--world``) with that kind.

The four alternate ``--repeats`` times (default 3) and the fastest run of each is kept (a busy
machine's figures scatter); reported: real-time factor (sim time / wall time) and its ratio to
the ideal world's, and the same with the process's CPU time (all its threads) for wall time,
which a shared machine disturbs less. ``--profile``: then one more ``scan_match`` session
under cProfile, its heaviest functions (own time) in the JSON.

``--replay S`` (default 1200; 0: none): then a realistic ``gps`` recording of S sim seconds and
its replay with the log's own configuration (the baseline) and with ``--set
localization.kind=scan_match``, alternating ``--repeats`` times, the fastest of each kept: scans
per second end to end (``replay_file``: reading, decoding, localization, mapping, comparisons).

Run: ``python bench/record_world.py [--duration S] [--repeats N] [--label NAME]``; writes
``bench/results/record_world.json`` (its ``runs`` keyed by ``--label``, so a before and an
after can sit side by side).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import platform
import pstats
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from youbot_logs.config import Config
from youbot_logs.presets import preset_config

MODES = ("ideal", "gps", "ekf", "scan_match")


def mode_config(base: Config, mode: str, world: str) -> Config:
    if mode == "ideal":
        return base.with_values({"world.profile": "ideal", "localization.kind": "gps"})
    return base.with_values({"world.profile": world, "localization.kind": mode})


def measure(
    world: str, duration: float, preset: str, repeats: int, profile: bool
) -> dict[str, Any]:
    from youbot_logs.recorder.session import Session
    from youbot_logs.sim import load_scene

    scene = load_scene("house")
    base = preset_config(preset) if preset != "seed" else Config()
    walls: dict[str, list[float]] = {m: [] for m in MODES}
    cpus: dict[str, list[float]] = {m: [] for m in MODES}
    sims: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        for m in MODES:
            Session(scene, mode_config(base, m, world), folder / "warm.mcap", duration=2.0).run()
        for _ in range(repeats):
            for m in MODES:
                t0, c0 = time.perf_counter(), time.process_time()
                summ = Session(
                    scene, mode_config(base, m, world), folder / f"{m}.mcap", duration=duration
                ).run()
                walls[m].append(time.perf_counter() - t0)
                cpus[m].append(time.process_time() - c0)
                sims[m] = summ.sim_time
        hot: list[dict[str, Any]] = []
        if profile:
            pr = cProfile.Profile()
            pr.enable()
            Session(
                scene, mode_config(base, "scan_match", world), folder / "p.mcap", duration=duration
            ).run()
            pr.disable()
            st = pstats.Stats(pr)
            total = sum(v[2] for v in st.stats.values())  # type: ignore[attr-defined]
            rows = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:20]  # type: ignore[attr-defined]
            for (file, line, fn), v in rows:
                hot.append(
                    {
                        "function": f"{Path(file).name}:{line}({fn})",
                        "calls": v[1],
                        "own_s": round(v[2], 4),
                        "share": round(v[2] / total, 4),
                    }
                )
    rtf = {m: sims[m] / min(walls[m]) for m in MODES}
    crtf = {m: sims[m] / min(cpus[m]) for m in MODES}
    rows_out = [
        {
            "mode": m,
            "real_time_factor": rtf[m],
            "over_ideal": rtf[m] / rtf["ideal"],
            "walls_s": walls[m],
            "cpu_real_time_factor": crtf[m],
            "cpu_over_ideal": crtf[m] / crtf["ideal"],
            "cpus_s": cpus[m],
            "sim_time_s": sims[m],
        }
        for m in MODES
    ]
    return {
        "world": world,
        "preset": preset,
        "duration": duration,
        "repeats": repeats,
        "rows": rows_out,
        "profile_scan_match": hot,
        "load_average": list(os.getloadavg()),
        "platform": platform.platform(),
    }


def replay_speed(world: str, duration: float, preset: str, repeats: int) -> dict[str, Any]:
    """Scans/s of a long ``gps`` log's replay: own configuration and ``scan_match``."""
    from youbot_logs.recorder.session import Session
    from youbot_logs.replay.run import replay_file
    from youbot_logs.sim import load_scene

    base = preset_config(preset) if preset != "seed" else Config()
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "gps.mcap"
        Session(load_scene("house"), mode_config(base, "gps", world), log, duration=duration).run()
        runs: tuple[tuple[str, list[str]], ...] = (
            ("own", []),
            ("scan_match", ["localization.kind=scan_match"]),
        )
        scans = 0
        for _ in range(repeats):
            for name, sets in runs:
                t0 = time.perf_counter()
                res = replay_file(log, sets)
                rate = res.summary.scans / (time.perf_counter() - t0)
                best[name] = max(best.get(name, 0.0), rate)
                scans = res.summary.scans
    return {
        "log_duration_s": duration,
        "scans": scans,
        "own_config_scans_per_s": best["own"],
        "scan_match_scans_per_s": best["scan_match"],
        "scan_match_over_own": best["scan_match"] / best["own"],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--world", default="realistic")
    ap.add_argument("--preset", default="seed")
    ap.add_argument("--label", default="current")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--replay", type=float, default=1200.0)
    ap.add_argument(
        "--out", type=Path, default=Path(__file__).parent / "results" / "record_world.json"
    )
    args = ap.parse_args(argv)
    rep = measure(args.world, args.duration, args.preset, args.repeats, args.profile)
    if args.replay > 0:
        rep["replay"] = replay_speed(args.world, args.replay, args.preset, args.repeats)
    rep["command"] = "python bench/record_world.py " + " ".join(
        sys.argv[1:] if argv is None else argv
    )
    old = json.loads(args.out.read_text()) if args.out.exists() else {"runs": {}}
    old["runs"][args.label] = rep
    args.out.write_text(json.dumps(old, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"house, {args.preset} stack, {args.duration:g} s, best of {args.repeats} ({args.label})")
    print(f"{'mode':>10} {'x real time':>11} {'/ ideal':>7} {'x cpu time':>10} {'/ ideal':>7}")
    for r in rep["rows"]:
        print(
            f"{r['mode']:>10} {r['real_time_factor']:>10.1f}x {r['over_ideal']:>7.2f} "
            f"{r['cpu_real_time_factor']:>9.1f}x {r['cpu_over_ideal']:>7.2f}"
        )
    if "replay" in rep:
        rp = rep["replay"]
        print(
            f"replay of a {rp['log_duration_s']:g} s gps log: own configuration "
            f"{rp['own_config_scans_per_s']:.0f} scans/s, scan_match "
            f"{rp['scan_match_scans_per_s']:.0f} ({rp['scan_match_over_own']:.2f})"
        )
    for h in rep["profile_scan_match"][:12]:
        print(f"  {h['share']:>6.1%} {h['own_s']:>7.3f} s {h['calls']:>6} {h['function']}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
