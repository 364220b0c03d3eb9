"""The damage campaign: many mutated copies of real recordings through every command.

Records two sessions with the real recorder (``--short`` s and ``--long`` s on the TRS house),
writes ``--files`` mutated copies (every kind of :mod:`youbot_logs.log.mutations`, seeded, a
``--long-share`` of them from the long session) and runs ``info``, ``recover``, ``replay``,
``export`` and ``view --rrd`` on each, in ``--jobs`` worker processes whose address space is
capped (``--memory-gib``) and where each command has ``--timeout`` s before the worker is killed
(a hang). Every run is judged by :func:`youbot_logs.cli.mutants.judge` (tracebacks, exit codes,
one-line errors, damage said, recover's losses). The baseline is the intact recording: every
command must exit 0 on it without a damage note.

Prints a table per command and ``recover``'s share of messages kept on single-bit flips, and writes
``bench/results/mutations.json`` (figures and every finding).

Run: ``python bench/mutations.py [--files 1000] [--jobs 2] [--short 20] [--long 300]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import selectors
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

from youbot_logs.cli import main as cli_main
from youbot_logs.cli import mutants as cm
from youbot_logs.log import mutations as mu

RESULTS = Path(__file__).resolve().parent / "results" / "mutations.json"
FLIPS = ("bit_flip", "chunk_bit", "bag_chunk_bit")
"""The single-bit-flip kinds: recover must keep everything but the chunk that holds the flip."""


# -- the worker: one process, many mutants -------------------------------------------------------


def worker(timeout: int, memory_gib: float, recycle: int) -> None:
    """Read tasks (JSON lines) on stdin, answer each with its outcomes on stdout. A command that
    runs past ``timeout`` s kills this process (SIGALRM's default action): the parent counts a
    hang and starts a new worker. After ``recycle`` files the worker says ``bye`` and ends (a
    fresh one takes over): every ``.rrd`` written leaves a few of rerun's threads behind, which
    under the address-space cap would end in "can't start new thread"."""
    limit = int(memory_gib * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    maps: dict[str, mu.FileMap] = {}
    out = sys.stdout
    for served, line in enumerate(sys.stdin, start=1):
        task = json.loads(line)
        src, work = Path(task["src"]), Path(task["work"])
        if task["src"] not in maps:
            maps[task["src"]] = mu.file_map(src)
        fm = maps[task["src"]]
        path = work / "mutant.mcap"
        m = mu.mutate(src, fm, task["kind"], task["seed"], path)
        head = {
            "kind": m.kind,
            "seed": m.seed,
            "description": m.description,
            "damaged_chunks": len(m.damaged_chunks),
            "lost_messages": m.lost_messages,
            "messages": fm.messages if m.messages is None else m.messages,
        }
        verdicts: dict[str, str] = {}
        for command in cm.COMMANDS:  # each result as it comes: a hang loses only the rest
            out.write(json.dumps({"event": "start", "command": command}) + "\n")
            out.flush()
            signal.alarm(timeout)
            o = cm.run(command, path, work)
            signal.alarm(0)
            problems = cm.judge(m, fm, path, o, work)
            if command in ("info", "recover"):
                verdicts[command] = cm.verdict(o)
            kept = None
            if command == "recover" and o.rc in (0, 3):
                kept = json.loads(o.out)["messages_kept"]
            result = {
                "command": command,
                "rc": o.rc,
                "seconds": o.seconds,
                "traceback": o.traceback,
                "problems": problems,
                "kept": kept,
            }
            out.write(json.dumps({"event": "result", **head, "result": result}) + "\n")
            out.flush()
        end = {"event": "done", **verdicts, "stream_reads": cm.stream_reads_to_end(path)}
        out.write(json.dumps(end) + "\n")
        out.flush()
        if served >= recycle:
            out.write(json.dumps({"event": "bye"}) + "\n")
            out.flush()
            return


# -- the parent ------------------------------------------------------------------------------------


@dataclass
class _Worker:
    proc: subprocess.Popen[bytes]
    work: Path
    task: dict[str, Any] | None = None
    command: str | None = None
    started: float = 0.0
    buf: bytes = b""
    killed: bool = False
    served: int = 0
    retiring: bool = False
    """It has served its files and will say bye."""


@dataclass
class Tally:
    runs: Counter[str] = field(default_factory=Counter)
    rc: dict[str, Counter[str]] = field(default_factory=dict)
    tracebacks: Counter[str] = field(default_factory=Counter)
    hangs: Counter[str] = field(default_factory=Counter)
    crashes: Counter[str] = field(default_factory=Counter)
    findings: Counter[str] = field(default_factory=Counter)
    silent_crc: Counter[str] = field(default_factory=Counter)
    seconds: dict[str, list[float]] = field(default_factory=dict)
    kept: dict[str, list[float]] = field(default_factory=dict)
    verdicts: int = 0
    """Files for which both ``info`` and ``recover`` gave a verdict."""
    disagree: list[str] = field(default_factory=list)
    """Files on which ``info`` and ``recover`` disagree."""
    intact_but_unreadable: list[str] = field(default_factory=list)
    """Files ``info`` calls intact that mcap's stream reader cannot read to the end."""
    details: list[dict[str, Any]] = field(default_factory=list)

    def add(self, log: str, answer: dict[str, Any]) -> None:
        r = answer["result"]
        c = r["command"]
        self.runs[c] += 1
        self.rc.setdefault(c, Counter())[str(r["rc"])] += 1
        self.seconds.setdefault(c, []).append(r["seconds"])
        if r["traceback"]:
            self.tracebacks[c] += 1
        if r["problems"]:
            self.findings[c] += 1
            if any("did not say so" in p for p in r["problems"]):
                self.silent_crc[c] += 1
            self.details.append(
                {
                    "log": log,
                    "kind": answer["kind"],
                    "seed": answer["seed"],
                    "mutation": answer["description"],
                    "command": c,
                    "rc": r["rc"],
                    "problems": r["problems"],
                }
            )
        if c == "recover" and answer["kind"] in FLIPS and r["kept"] is not None:
            self.kept.setdefault(log, []).append(r["kept"] / answer["messages"])

    def verdict(self, log: str, task: dict[str, Any], done: dict[str, Any]) -> None:
        """The verdicts of one file's ``info`` and ``recover``, held against each other and
        against mcap's stream reader."""
        name = f"{log} {task['kind']} {task['seed']}"
        info, rec = done.get("info"), done.get("recover")
        if info is None or rec is None:
            return
        self.verdicts += 1
        if not cm.agree(info, rec):
            self.disagree.append(f"{name}: info {info}, recover {rec}")
        if info == "intact" and not done.get("stream_reads", True):
            self.intact_but_unreadable.append(name)

    def lost(self, log: str, task: dict[str, Any], command: str, what: str) -> None:
        (self.hangs if what == "hang" else self.crashes)[command] += 1
        self.runs[command] += 1
        self.details.append(
            {"log": log, "kind": task["kind"], "seed": task["seed"], "command": command,
             "problems": [what]}
        )  # fmt: skip


def _spawn(args: argparse.Namespace, work: Path) -> _Worker:
    work.mkdir(parents=True, exist_ok=True)
    proc = subprocess.Popen(
        [sys.executable, __file__, "--worker", "--timeout", str(args.timeout),
         "--memory-gib", str(args.memory_gib), "--recycle", str(args.recycle)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        bufsize=0,
    )  # fmt: skip
    return _Worker(proc, work)


def _record(path: Path, seconds: float) -> Path:
    if not path.exists():
        argv = ["record", "-o", str(path), "--duration", str(seconds), "--quiet", "--force"]
        if cli_main(argv) != 0:
            raise SystemExit(f"could not record {path}")
    return path


def campaign(args: argparse.Namespace, tmp: Path) -> tuple[Tally, dict[str, Any]]:
    logs = {
        "short": _record(tmp / f"short-{args.short:g}s.mcap", args.short),
        "long": _record(tmp / f"long-{args.long:g}s.mcap", args.long),
    }
    baseline: dict[str, Any] = {}
    for name, path in logs.items():  # the intact recordings: exit 0, no damage note
        fm = mu.file_map(path)
        intact = mu.Mutation("intact", 0, "the recording itself", ())
        for command in cm.COMMANDS:
            o = cm.run(command, path, tmp)
            baseline[f"{name} {command}"] = {"rc": o.rc, "seconds": o.seconds}
            problems = cm.judge(intact, fm, path, o, tmp)
            noted = "damaged (" in o.err or '"damaged": true' in o.out
            if o.rc != 0 or problems or noted:
                raise SystemExit(f"the intact {name} recording fails {command}: {o.err[-300:]}")
        baseline[name] = {"bytes": fm.size, "chunks": len(fm.chunks), "messages": fm.messages}
    rng = np.random.default_rng(args.seed)
    tasks = []
    for f in range(args.files):
        log = "long" if rng.random() < args.long_share else "short"
        kind = mu.KINDS[f % len(mu.KINDS)]
        seed = args.seed * 10**6 + f
        tasks.append({"log": log, "src": str(logs[log]), "kind": kind, "seed": seed})
    tally = Tally()
    workers = [_spawn(args, tmp / f"w{k}") for k in range(args.jobs)]
    sel = selectors.DefaultSelector()
    for w in workers:
        assert w.proc.stdout is not None
        sel.register(w.proc.stdout, selectors.EVENT_READ, w)
    pending = list(reversed(tasks))
    done = 0
    t0 = time.perf_counter()

    def feed(w: _Worker) -> None:
        if not pending:
            w.task = None
            return
        w.task = pending.pop()
        assert w.proc.stdin is not None
        w.proc.stdin.write((json.dumps({**w.task, "work": str(w.work)}) + "\n").encode())
        w.proc.stdin.flush()
        w.started = time.perf_counter()

    def restart(w: _Worker) -> None:
        sel.unregister(w.proc.stdout)
        w.proc = _spawn(args, w.work).proc
        w.buf, w.served, w.retiring, w.command, w.killed = b"", 0, False, None, False
        sel.register(w.proc.stdout, selectors.EVENT_READ, w)
        feed(w)

    def handle(w: _Worker, msg: dict[str, Any]) -> bool:
        """One message of a worker; False once it said bye (it was restarted)."""
        nonlocal done
        if msg["event"] == "start":
            w.command = msg["command"]
            return True
        if msg["event"] == "bye":  # recycled: a fresh worker takes over
            w.proc.wait()
            restart(w)
            return False
        assert w.task is not None
        if msg["event"] == "result":
            tally.add(w.task["log"], msg)
            return True
        tally.verdict(w.task["log"], w.task, msg)
        done += 1
        if done % 50 == 0:
            rate = done / (time.perf_counter() - t0)
            print(f"{done}/{len(tasks)} files, {rate:.1f} files/s", file=sys.stderr)
        w.served += 1
        w.task = None
        if w.served < args.recycle:
            feed(w)
        else:
            w.retiring = True
        return True

    for w in workers:
        feed(w)
    watchdog = args.timeout * len(cm.COMMANDS) + 120
    while any(w.task is not None or w.retiring for w in workers):
        for key, _ in sel.select(timeout=1.0):
            w = key.data
            assert w.proc.stdout is not None
            chunk = os.read(w.proc.stdout.fileno(), 1 << 16)
            if not chunk:  # the worker died: a hang (SIGALRM) or a crash
                code = w.proc.wait()
                hung = code == -signal.SIGALRM or w.killed
                what = "hang" if hung else f"crash (exit {code})"
                if w.task is not None:
                    tally.lost(w.task["log"], w.task, w.command or "?", what)
                    done += 1
                restart(w)
                continue
            # several lines may come in one read (a result and a bye): handle each
            *lines, w.buf = (w.buf + chunk).split(b"\n")
            for line in lines:
                if not handle(w, json.loads(line)):
                    break
        for w in workers:  # a worker stuck beyond every per-command alarm: kill it
            if w.task is not None and time.perf_counter() - w.started > watchdog:
                w.killed = True
                w.proc.kill()
    for w in workers:
        if w.proc.stdin is not None:
            w.proc.stdin.close()
        w.proc.wait(timeout=30)
    baseline["wall_s"] = time.perf_counter() - t0
    return tally, baseline


def report(args: argparse.Namespace, tally: Tally, baseline: dict[str, Any]) -> dict[str, Any]:
    table = Table(
        title=f"mutation campaign: {args.files} files x {len(cm.COMMANDS)} commands",
        box=box.SIMPLE_HEAD,
        caption="exit codes 0 / 1 / 3; traceback, hang (over the time limit), crash (the worker "
        "died otherwise), wrong (any broken rule), silent (a damaged chunk not reported)",
    )
    widths = {"command": 7, "0/1/3": 11}
    for col in ("command", "runs", "0/1/3", "traceb.", "hang", "crash", "wrong", "silent",
                "max s"):  # fmt: skip
        table.add_column(
            col,
            justify="right" if col != "command" else "left",
            no_wrap=True,
            min_width=widths.get(col, len(col)),
        )
    rows = {}
    for c in cm.COMMANDS:
        rc = tally.rc.get(c, Counter())
        secs = tally.seconds.get(c, [0.0])
        rows[c] = {
            "runs": tally.runs[c],
            "exit_codes": dict(rc),
            "tracebacks": tally.tracebacks[c],
            "hangs": tally.hangs[c],
            "crashes": tally.crashes[c],
            "findings": tally.findings[c],
            "silent_crc": tally.silent_crc[c],
            "median_s": statistics.median(secs),
            "max_s": max(secs),
        }
        table.add_row(
            c,
            str(tally.runs[c]),
            f"{rc['0']}/{rc['1']}/{rc['3']}",
            str(tally.tracebacks[c]),
            str(tally.hangs[c]),
            str(tally.crashes[c]),
            str(tally.findings[c]),
            str(tally.silent_crc[c]),
            f"{max(secs):.1f}",
        )
    console = Console()
    console.print(table)
    kept = {}
    for log, shares in sorted(tally.kept.items()):
        kept[log] = {
            "files": len(shares),
            "median": statistics.median(shares),
            "min": min(shares),
            "mean": statistics.fmean(shares),
        }
        console.print(
            f"recover on single-bit flips, {log} recording: {len(shares)} files, median "
            f"{100 * kept[log]['median']:.2f} % of the messages kept "
            f"(min {100 * min(shares):.2f} %)",
            soft_wrap=True,
        )
    every = [s for shares in tally.kept.values() for s in shares]
    if every:
        console.print(
            f"recover on single-bit flips, all: median {100 * statistics.median(every):.2f} %",
            soft_wrap=True,
        )
    console.print(
        f"info and recover agree on {tally.verdicts - len(tally.disagree)} of {tally.verdicts} "
        f"files; info calls intact {len(tally.intact_but_unreadable)} file(s) that mcap's "
        "stream reader cannot read to the end",
        soft_wrap=True,
    )
    for d in (tally.disagree + tally.intact_but_unreadable)[:10]:
        console.print(f"disagreement: {d}", soft_wrap=True, markup=False, highlight=False)
    for d in tally.details[:10]:
        console.print(f"finding: {d}", soft_wrap=True, markup=False, highlight=False)
    return {
        "files": args.files,
        "jobs": args.jobs,
        "timeout_s": args.timeout,
        "memory_gib": args.memory_gib,
        "short_s": args.short,
        "long_s": args.long,
        "long_share": args.long_share,
        "seed": args.seed,
        "kinds": list(mu.KINDS),
        "baseline": baseline,
        "commands": rows,
        "recover_kept_on_single_bit_flips": kept,
        "recover_kept_median_all": statistics.median(every) if every else None,
        "verdicts": tally.verdicts,
        "info_recover_disagree": tally.disagree,
        "info_intact_stream_unreadable": tally.intact_but_unreadable,
        "findings": tally.details,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--files", type=int, default=1000, help="mutated files (default 1000)")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--short", type=float, default=20.0, help="short recording, s (20)")
    parser.add_argument("--long", type=float, default=300.0, help="long recording, s (300)")
    parser.add_argument(
        "--long-share", type=float, default=0.1, help="share of files from the long one (0.1)"
    )
    parser.add_argument("--timeout", type=int, default=60, help="per command, s (60)")
    parser.add_argument("--memory-gib", type=float, default=4.0, help="address space cap (4)")
    parser.add_argument("--seed", type=int, default=12, help="campaign seed (12)")
    parser.add_argument("--keep", metavar="DIR", help="record into DIR and keep the recordings")
    parser.add_argument(
        "--recycle", type=int, default=10, help="files per worker process before a fresh one (10)"
    )
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    # Run as a script, this folder comes first on sys.path, and bench/replay.py would shadow the
    # replay package the CLI imports.
    here = Path(__file__).resolve().parent
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != here]
    if args.worker:
        worker(args.timeout, args.memory_gib, args.recycle)
        return
    if args.keep:
        tmp = Path(args.keep)
        tmp.mkdir(parents=True, exist_ok=True)
        tally, baseline = campaign(args, tmp)
    else:
        with tempfile.TemporaryDirectory() as d:
            tally, baseline = campaign(args, Path(d))
    result = report(args, tally, baseline)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
