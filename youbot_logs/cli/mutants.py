"""Running the commands that read a log on a mutant (see :mod:`youbot_logs.log.mutations`), and
judging what they did: no traceback, a documented exit code, one line naming the file, damage
said, and ``recover`` keeping what it should. Used by tests/test_mutations.py and
bench/mutations.py."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from youbot_logs.log.mutations import FileMap, Mutation
from youbot_logs.log.reader import LogReader

COMMANDS = ("info", "recover", "replay", "export", "view")
"""Every command that reads a log."""
EXIT_CODES = {
    "info": (0, 1),
    "recover": (0, 1, 3),
    "replay": (0, 1),
    "export": (0, 1),
    "view": (0, 1),
}
"""What each command may exit with on a damaged file (3: recover lost something)."""


def argv(command: str, path: Path, work: Path) -> list[str]:
    """The command line of ``command`` on ``path``, its outputs in ``work``."""
    return {
        "info": ["info", str(path), "--json"],
        "recover": ["recover", str(path), "-o", str(work / "recovered.mcap"), "--force", "--json"],
        "replay": ["replay", str(path), "--json"],
        "export": ["export", str(path), "-o", str(work / "tables"), "--force"],
        "view": ["view", str(path), "--rrd", str(work / "view.rrd"), "--force"],
    }[command]


@dataclass(frozen=True)
class Outcome:
    """One command on one mutant."""

    command: str
    rc: int | None
    """None: an exception escaped the CLI (a traceback)."""
    seconds: float
    out: str
    err: str

    @property
    def traceback(self) -> bool:
        return self.rc is None or "Traceback (most recent call last)" in self.err


def verdict(o: Outcome) -> str:
    """What ``info --json`` or ``recover --json`` said of a file: ``refused`` (exit 1),
    ``damaged`` or ``intact``; ``broken`` when it gave no report (a traceback)."""
    if o.rc == 1:
        return "refused"
    try:
        return "damaged" if json.loads(o.out)["damaged"] else "intact"
    except (ValueError, KeyError, TypeError):
        return "broken"


def agree(info: str, recover: str) -> bool:
    """``info`` and ``recover`` give one verdict (a file one of them refuses is not counted
    against them: ``recover`` refuses files with nothing to salvage that ``info`` can still
    describe)."""
    return info == recover or "refused" in (info, recover)


def stream_reads_to_end(path: Path) -> bool:
    """Whether mcap's stream reader (what Foxglove and every non-seeking reader uses) reads
    ``path`` to its end."""
    from mcap.stream_reader import StreamReader

    try:
        with open(path, "rb") as f:
            for _ in StreamReader(f).records:
                pass
    except Exception:  # whatever it raises, a stream reader stops there
        return False
    return True


def run(command: str, path: Path, work: Path) -> Outcome:
    """Run ``command`` on ``path`` in this process (stdout and stderr captured)."""
    import contextlib
    import time
    import traceback

    from youbot_logs.cli import main

    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    rc: int | None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv(command, path, work))
        except Exception:  # the harness's point: whatever escapes the CLI is a finding
            rc = None
            traceback.print_exc(file=err)
    return Outcome(command, rc, time.perf_counter() - t0, out.getvalue(), err.getvalue())


def judge(mutation: Mutation, fm: FileMap, path: Path, o: Outcome, work: Path) -> list[str]:
    """What ``o`` did wrong on the mutant ``path`` (empty: nothing). The rules: no
    traceback; a documented exit code; an error is one line naming the file (after, at most,
    one-line damage warnings); a file whose chunk bytes were touched is either refused or said
    to be damaged; ``recover`` never invents or duplicates messages, says something was lost
    whenever it kept fewer, keeps every chunk but the one a single flipped bit hit, and writes a
    valid indexed file."""
    problems: list[str] = []
    if o.traceback:
        return [f"traceback: {o.err.strip().splitlines()[-1] if o.err.strip() else '?'}"]
    if o.rc not in EXIT_CODES[o.command]:
        problems.append(f"exit code {o.rc}")
    lines = o.err.strip().splitlines()
    if o.rc == 1:
        if not lines or not lines[-1].startswith("youbot-logs: ") or path.name not in lines[-1]:
            problems.append(f"error is not one line naming the file: {o.err.strip()[:200]!r}")
        elif any("damaged (" not in ln for ln in lines[:-1]):
            problems.append(f"more than the error on stderr: {o.err.strip()[:200]!r}")
        return problems
    if o.command in ("info", "recover", "replay"):
        try:
            report = json.loads(o.out)
        except ValueError:
            return [*problems, f"--json printed no JSON object: {o.out[:200]!r}"]
        noted = bool(report.get("damaged"))
    else:
        report = {}
        noted = any(ln.startswith(f"{path}: damaged (") for ln in lines)
    if mutation.damaged_chunks and not mutation.rewritten and not noted:
        problems.append("a chunk was damaged, and the command did not say so")
    if mutation.stream_broken and o.command in ("info", "recover") and not noted:
        problems.append("a stream reader stops in this file, and the command did not say so")
    if o.command == "recover":
        problems.extend(_judge_recover(mutation, fm, report, o, work))
    return problems


def _judge_recover(
    mutation: Mutation, fm: FileMap, report: dict[str, Any], o: Outcome, work: Path
) -> list[str]:
    problems: list[str] = []
    kept = int(report["messages_kept"])
    total = fm.messages if mutation.messages is None else mutation.messages
    if not mutation.rewritten:
        if kept > total:
            problems.append(f"recover kept {kept} messages of {total}: duplicates")
        if o.rc == 0 and kept != total:
            problems.append(f"recover kept {kept} of {total} and said nothing was lost")
        if mutation.lost_messages is not None and kept not in (
            total,
            total - mutation.lost_messages,
        ):
            problems.append(
                f"one flipped bit: kept {kept}, expected {total - mutation.lost_messages}"
            )
    recovered = LogReader(work / "recovered.mcap")
    if not recovered.indexed or recovered.damaged or recovered.summary.message_count != kept:
        problems.append("recover wrote an invalid file")
    return problems


__all__ = ["COMMANDS", "EXIT_CODES", "Outcome", "argv", "judge", "run"]
