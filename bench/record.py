"""Benchmark: real-time factor of a default recording (house, seed strategy, 300 s, seed 0).

The session is the real one (``recorder.session.Session``: pybullet, mapping, planning, control,
MCAP writing). The named baseline is the bare simulator over the same number of control steps
(``World.drive`` + ``World.scan`` every ``sensor.period_s``, no stack, no log), so the ratio shows
what the explore stack and the log cost on top of the physics.

Run: ``python bench/record.py`` (``--duration S``, ``--out PATH``). Prints a table and writes JSON
(default ``bench/results/record.json``). Target: real-time factor >= 20.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from recorder.session import Session
from youbot_logs.config import Config
from youbot_logs.sim import World, load_scene, pybullet_version

TARGET_RTF = 20.0


def bare_sim(duration: float, cfg: Config) -> float:
    """Wall seconds of the simulator alone for ``duration`` sim seconds."""
    scene = load_scene("house")
    steps = round(duration / cfg.sim.dt)
    every = round(cfg.sensor.period_s / cfg.sim.dt)
    with World(scene, cfg) as world:
        t0 = time.perf_counter()
        for k in range(steps):
            if k % every == 0:
                world.scan()
            world.drive(0.3, 0.0, 0.2)  # a slow circle: some motion, few collisions
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--out", default="bench/results/record.json")
    args = ap.parse_args()
    cfg = Config()
    with tempfile.TemporaryDirectory() as d:
        # Warm-up: numba kernels are compiled (or loaded from cache) outside the timing.
        Session(load_scene("house"), cfg, Path(d) / "warm.mcap", duration=2.0).run()
        t0 = time.perf_counter()
        summary = Session(
            load_scene("house"), cfg, Path(d) / "bench.mcap", duration=args.duration
        ).run()
        wall = time.perf_counter() - t0
    sim_wall = bare_sim(args.duration, cfg)
    rtf = summary.sim_time / wall
    rtf_sim = args.duration / sim_wall
    result = {
        "duration_s": summary.sim_time,
        "wall_s": wall,
        "real_time_factor": rtf,
        "baseline": "bare simulator (drive + scan, no stack, no log)",
        "baseline_wall_s": sim_wall,
        "baseline_real_time_factor": rtf_sim,
        "ratio_session_over_baseline_wall": wall / sim_wall,
        "target_real_time_factor": TARGET_RTF,
        "meets_target": rtf >= TARGET_RTF,
        "coverage": summary.coverage,
        "collisions": summary.collisions,
        "messages": summary.messages,
        "file_bytes": summary.file_size,
        "python": platform.python_version(),
        "pybullet": pybullet_version(),
    }
    t = Table(title=f"record: house, seed strategy, {args.duration:.0f} s sim")
    for col in ("run", "wall s", "real-time factor", "vs baseline"):
        t.add_column(col, justify="right")
    t.add_row("full session", f"{wall:.2f}", f"{rtf:.1f}x", f"{wall / sim_wall:.2f}x wall")
    t.add_row("bare simulator (baseline)", f"{sim_wall:.2f}", f"{rtf_sim:.1f}x", "1.00x")
    Console().print(t)
    Console().print(
        f"target >= {TARGET_RTF:.0f}x: {'met' if rtf >= TARGET_RTF else 'NOT met'}; coverage "
        f"{summary.coverage:.1%}, collisions {summary.collisions}"
    )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
