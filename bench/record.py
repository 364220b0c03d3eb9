"""Benchmark: real-time factor of a default recording (house, seed strategy, 300 s, seed 0).

The session is the real one (``recorder.session.Session``: pybullet, mapping, planning, control,
MCAP writing). The named baseline is the bare simulator over the same number of control steps
(``World.drive`` + ``World.scan`` every ``sensor.period_s``, no stack, no log), so the ratio shows
what the explore stack and the log cost on top of the physics. Also ``youbot-logs record`` of the
same session as a whole process (start-up included; target >= 60x real time, >= 0.5 of the
bare simulator's rate).

The whole process runs with Python's bytecode cache on (``PYTHONDONTWRITEBYTECODE`` unset,
``PYTHONPYCACHEPREFIX`` a temporary folder filled by an unmeasured ``--duration 1`` run), as for
an installed package whose ``.pyc`` files pip wrote (bench/startup.py does the same);
``--no-bytecode`` measures a process that compiles the package's sources at every start.
``--repeats N`` times the process and the bare simulator N times each, alternately, and keeps
the fastest of each (the figures of a busy machine scatter).

Checkpoints (``/youbot_logs/checkpoint``, issue 29): the same session is also recorded in
process without them (``log.checkpoint_period_s = 0``, ``log.checkpoint_plans = false``),
alternately with the session with them, ``--repeats`` times each (fastest kept); the table gives
their cost on wall time and on file size (targets: <= 5 % each).

Run: ``python bench/record.py`` (``--duration S``, ``--scene S``, ``--preset seed|best``,
``--repeats N``, ``--no-bytecode``, ``--out PATH``). ``--live`` measures only the live figure:
the session with a live Rerun stream (``record --connect`` to a headless sink this script
starts) against the same session without, alternately, the fastest of each (target >= 0.8x the
speed); it also checks that the two logs are byte-identical. Prints a table and writes JSON (default
``bench/results/record.json``; with a scene or preset, ``record_PRESET_SCENE.json``). Targets:
real-time factor >= 20 on the house, >= 10 on a 40 m floor (``--preset best --scene
office:7``, 39 m). A session that ends before ``--duration`` (the best stack's ``explored``) is
timed over the sim time it ran, and so is its baseline.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from youbot_logs.config import Config
from youbot_logs.presets import preset_config
from youbot_logs.recorder.session import Session
from youbot_logs.sim import Scene, World, load_scene, pybullet_version

TARGET_RTF = 20.0
TARGET_RTF_FLOOR = 10.0
"""On a 40 m floor (any scene but the house)."""


def bare_sim(duration: float, cfg: Config, scene: Scene) -> float:
    """Wall seconds of the simulator alone for ``duration`` sim seconds in ``scene``."""
    steps = round(duration / cfg.sim.dt)
    every = round(cfg.sensor.period_s / cfg.sim.dt)
    with World(scene, cfg) as world:
        t0 = time.perf_counter()
        for k in range(steps):
            if k % every == 0:
                world.scan()
            world.drive(0.3, 0.0, 0.2)  # a slow circle: some motion, few collisions
        return time.perf_counter() - t0


def whole_process(
    path: Path, duration: float, scene: str, preset: str, env: dict[str, str] | None = None
) -> float:
    """Wall seconds of ``youbot-logs record`` of the same session, from exec to exit."""
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "youbot_logs.cli",
            "record",
            "-o",
            str(path),
            "--duration",
            str(duration),
            "--scene",
            scene,
            "--preset",
            preset,
            "--quiet",
            "--force",
        ],
        check=True,
        capture_output=True,
        env=env,
    )
    return time.perf_counter() - t0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def live_comparison(
    scene: Scene, cfg: Config, duration: float, repeats: int, folder: Path
) -> dict[str, object]:
    """Issue 30: the same session recorded with and without a live Rerun stream (``record
    --connect``'s observer, to a headless ``rerun --serve-grpc --save`` sink started here),
    alternately, ``repeats`` times each; the fastest of each. Also checks that the two logs
    are byte-identical."""
    from youbot_logs.replay.display.live import LiveRerun, answers

    os.environ.setdefault("RUST_LOG", "off")
    port = _free_port()
    exe = Path(sys.executable).parent / "rerun"
    sink = subprocess.Popen(
        [
            str(exe) if exe.exists() else "rerun",
            "--serve-grpc",
            "--port",
            str(port),
            "--bind",
            "127.0.0.1",
            "--save",
            str(folder / "live.rrd"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    warnings: list[str] = []
    try:
        deadline = time.monotonic() + 30
        while not answers("127.0.0.1", port, 0.3):
            if time.monotonic() > deadline:
                raise SystemExit("the headless Rerun sink did not start")
            time.sleep(0.1)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        plain_walls: list[float] = []
        live_walls: list[float] = []
        plain_cpu: list[float] = []
        live_cpu: list[float] = []
        sent = 0
        for k in range(max(1, repeats)):
            c0, t0 = time.process_time(), time.perf_counter()
            plain = Session(scene, cfg, folder / "plain.mcap", duration=duration).run()
            plain_walls.append(time.perf_counter() - t0)
            plain_cpu.append(time.process_time() - c0)
            obs = LiveRerun.connect(url, warnings.append, name=f"bench{k}")
            c0, t0 = time.process_time(), time.perf_counter()
            Session(scene, cfg, folder / "live.mcap", duration=duration, observers=[obs]).run()
            live_walls.append(time.perf_counter() - t0)
            live_cpu.append(time.process_time() - c0)
            sent = obs.sent
        identical = (folder / "plain.mcap").read_bytes() == (folder / "live.mcap").read_bytes()
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(sink.pid, signal.SIGTERM)
        sink.wait()
    plain_wall, live_wall = min(plain_walls), min(live_walls)
    return {
        "sim_time_s": plain.sim_time,
        "plain_wall_s": plain_wall,
        "live_wall_s": live_wall,
        "plain_walls_s": plain_walls,
        "live_walls_s": live_walls,
        "speed_ratio_live_over_plain": plain_wall / live_wall,
        "loop_cpu_s_plain": min(plain_cpu),
        "loop_cpu_s_live": min(live_cpu),
        "loop_cpu_ratio_plain_over_live": min(plain_cpu) / min(live_cpu),
        "target_ratio": 0.8,
        "logs_byte_identical": identical,
        "messages_drawn_live": sent,
        "warnings": warnings,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--scene", default="house", help="house, random:N, office:N, ... (house)")
    ap.add_argument("--preset", default="seed", help="seed (the defaults) or best")
    ap.add_argument("--out", default=None, help="default bench/results/record[_PRESET_SCENE].json")
    ap.add_argument("--repeats", type=int, default=1, help="process and baseline runs (fastest)")
    ap.add_argument(
        "--no-bytecode", action="store_true", help="no .pyc cache (PYTHONDONTWRITEBYTECODE=1)"
    )
    ap.add_argument(
        "--live",
        action="store_true",
        help="only the live comparison: the session with and without a live Rerun stream",
    )
    args = ap.parse_args()
    cfg = preset_config(args.preset)
    scene = load_scene(args.scene)
    if args.live:
        with tempfile.TemporaryDirectory() as d:
            Session(scene, cfg, Path(d) / "warm.mcap", duration=2.0).run()
            got = live_comparison(scene, cfg, args.duration, args.repeats, Path(d))
        got.update(scene=args.scene, preset=args.preset, load_average=list(os.getloadavg()))
        t = Table(title=f"record with a live Rerun stream: {args.scene}, {args.preset} stack")
        for col in ("run", "wall s", "real-time factor"):
            t.add_column(col, justify="right")
        sim = float(got["sim_time_s"])  # type: ignore[arg-type]
        for name, key in (("without (baseline)", "plain_wall_s"), ("--connect", "live_wall_s")):
            wall = float(got[key])  # type: ignore[arg-type]
            t.add_row(name, f"{wall:.2f}", f"{sim / wall:.1f}x")
        Console().print(t)
        ratio = float(got["speed_ratio_live_over_plain"])  # type: ignore[arg-type]
        Console().print(
            f"CPU of the recording process (loop, and Rerun's threads): "
            f"{got['loop_cpu_s_plain']:.2f} s without, {got['loop_cpu_s_live']:.2f} s with"
        )
        Console().print(
            f"speed with the live stream / without: {ratio:.2f} (target >= 0.8: "
            f"{'met' if ratio >= 0.8 else 'NOT met'}); logs byte-identical: "
            f"{got['logs_byte_identical']}"
        )
        tag = f"{args.preset}_{args.scene.replace(':', '_')}"
        out = Path(args.out or f"bench/results/record_live_{tag}.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(got, indent=2) + "\n")
        return
    with tempfile.TemporaryDirectory() as d:
        # Warm-up: numba kernels are compiled (or loaded from cache) outside the timing.
        Session(scene, cfg, Path(d) / "warm.mcap", duration=2.0).run()
        t0 = time.perf_counter()
        summary = Session(scene, cfg, Path(d) / "bench.mcap", duration=args.duration).run()
        wall = time.perf_counter() - t0
        env = dict(os.environ)
        if args.no_bytecode:
            env["PYTHONDONTWRITEBYTECODE"] = "1"
        else:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            env["PYTHONPYCACHEPREFIX"] = str(Path(d) / "pyc")
            whole_process(Path(d) / "fill.mcap", 1.0, args.scene, args.preset, env)
        plain_cfg = dataclasses.replace(
            cfg,
            log=dataclasses.replace(cfg.log, checkpoint_period_s=0.0, checkpoint_plans=False),
        )
        ck_walls, plain_walls = [wall], []
        plain_size = 0
        for r in range(max(1, args.repeats)):
            t0 = time.perf_counter()
            plain = Session(scene, plain_cfg, Path(d) / "plain.mcap", duration=args.duration).run()
            plain_walls.append(time.perf_counter() - t0)
            plain_size = plain.file_size
            if r + 1 < max(1, args.repeats):
                t0 = time.perf_counter()
                Session(scene, cfg, Path(d) / "bench.mcap", duration=args.duration).run()
                ck_walls.append(time.perf_counter() - t0)
        wall = min(ck_walls)
        process_walls: list[float] = []
        sim_walls: list[float] = []
        for _ in range(max(1, args.repeats)):
            cli = Path(d) / "cli.mcap"
            process_walls.append(whole_process(cli, args.duration, args.scene, args.preset, env))
            sim_walls.append(bare_sim(summary.sim_time, cfg, scene))
    process_wall = min(process_walls)
    sim_wall = min(sim_walls)
    rtf = summary.sim_time / wall
    rtf_sim = summary.sim_time / sim_wall
    target = TARGET_RTF if args.scene == "house" else TARGET_RTF_FLOOR
    result = {
        "scene": args.scene,
        "preset": args.preset,
        "end": summary.reason,
        "duration_s": summary.sim_time,
        "wall_s": wall,
        "real_time_factor": rtf,
        "baseline": "bare simulator (drive + scan, no stack, no log)",
        "baseline_wall_s": sim_wall,
        "baseline_real_time_factor": rtf_sim,
        "ratio_session_over_baseline_wall": wall / sim_wall,
        "process_wall_s": process_wall,
        "process_real_time_factor": summary.sim_time / process_wall,
        "process_rtf_over_baseline_rtf": sim_wall / process_wall,
        "process_walls_s": process_walls,
        "baseline_walls_s": sim_walls,
        "checkpoints_wall_s": wall,
        "no_checkpoints_wall_s": min(plain_walls),
        "checkpoint_wall_cost": wall / min(plain_walls) - 1.0,
        "checkpoint_walls_s": ck_walls,
        "no_checkpoint_walls_s": plain_walls,
        "no_checkpoints_file_bytes": plain_size,
        "checkpoint_size_cost": summary.file_size / plain_size - 1.0,
        "bytecode_cache": not args.no_bytecode,
        "load_average": list(os.getloadavg()),
        "target_real_time_factor": target,
        "meets_target": rtf >= target,
        "coverage": summary.coverage,
        "collisions": summary.collisions,
        "messages": summary.messages,
        "file_bytes": summary.file_size,
        "python": platform.python_version(),
        "pybullet": pybullet_version(),
    }
    t = Table(
        title=f"record: {args.scene}, {args.preset} stack, {summary.sim_time:.0f} s sim "
        f"({summary.reason})"
    )
    for col in ("run", "wall s", "real-time factor", "vs baseline"):
        t.add_column(col, justify="right")
    t.add_row("full session", f"{wall:.2f}", f"{rtf:.1f}x", f"{wall / sim_wall:.2f}x wall")
    t.add_row(
        "youbot-logs record (process)",
        f"{process_wall:.2f}",
        f"{summary.sim_time / process_wall:.1f}x",
        f"{process_wall / sim_wall:.2f}x wall",
    )
    t.add_row("bare simulator (baseline)", f"{sim_wall:.2f}", f"{rtf_sim:.1f}x", "1.00x")
    plain_wall = min(plain_walls)
    t.add_row(
        "session without checkpoints",
        f"{plain_wall:.2f}",
        f"{summary.sim_time / plain_wall:.1f}x",
        f"{plain_wall / sim_wall:.2f}x wall",
    )
    Console().print(t)
    Console().print(
        f"checkpoints cost {wall / plain_wall - 1.0:+.1%} wall time and "
        f"{summary.file_size / plain_size - 1.0:+.1%} file size ({summary.file_size:,} vs "
        f"{plain_size:,} bytes; targets <= 5 % each)"
    )
    Console().print(
        f"target >= {target:.0f}x: {'met' if rtf >= target else 'NOT met'}; coverage "
        f"{summary.coverage:.1%}, collisions {summary.collisions}"
    )
    prtf = summary.sim_time / process_wall
    Console().print(
        f"whole process: {prtf:.1f}x real time (target >= 60x: "
        f"{'met' if prtf >= 60 else 'NOT met'}), {sim_wall / process_wall:.2f} of the bare "
        f"simulator's rate (>= 0.5: {'met' if sim_wall / process_wall >= 0.5 else 'NOT met'})"
    )
    default = (
        "record"
        if (args.preset, args.scene) == ("seed", "house")
        else (f"record_{args.preset}_{args.scene.replace(':', '_')}")
    )
    out = Path(args.out or f"bench/results/{default}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
