"""A seeded mutation suite (issue 12): 300 damaged copies of a short real recording, every kind of
damage of :mod:`youbot_logs.log.mutations`, every command that reads a log.

Each mutant goes through ``info`` and ``recover``, and in turn through ``replay``, ``export`` or
``view`` (so each of those sees 100 mutants of every kind).
:func:`youbot_logs.cli.mutants.judge` holds the rules: no traceback, no hang (30 s each), a
documented exit code, an error that is one line naming the file, a damaged chunk always said so
(or the file refused), and ``recover`` keeping exactly every chunk but the one a flipped bit
hit, never a duplicate, exit 3 whenever it kept less. ``bench/mutations.py`` runs the longer
campaign (1,000 files, a 300 s recording too, memory capped)."""

from __future__ import annotations

import json
import signal
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

import pytest
import rerun as rr
from conftest import record

from youbot_logs.cli import mutants as cm
from youbot_logs.log import mutations as mu

MUTANTS = 300
PER_KIND = -(-MUTANTS // len(mu.KINDS))
SEED = 12
TIME_LIMIT_S = 30


class Hang(Exception):
    """A command ran past its time limit."""


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, mu.FileMap]:
    path = record(tmp_path_factory.mktemp("mutants") / "source.mcap", duration=5.0, seed=3)
    return path, mu.file_map(path)


def _time_limit(signum: int, frame: FrameType | None) -> None:
    raise Hang


@pytest.fixture
def alarm() -> Iterator[None]:
    previous = signal.signal(signal.SIGALRM, _time_limit)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def _mutants() -> list[tuple[str, int]]:
    return [(kind, SEED * 1000 + k) for k in range(PER_KIND) for kind in mu.KINDS][:MUTANTS]


def test_the_suite_covers_every_kind_and_command() -> None:
    mutants = _mutants()
    assert len(mutants) == MUTANTS
    assert {k for k, _ in mutants} == set(mu.KINDS)
    third = {cm.COMMANDS[2 + i % 3] for i in range(len(mutants))}
    assert third == {"replay", "export", "view"}


def test_every_mutant_ends_in_one_line_or_a_salvage(
    source: tuple[Path, mu.FileMap], tmp_path: Path, alarm: None
) -> None:
    rr.set_strict_mode(True)
    src, fm = source
    assert len(fm.chunks) >= 5 and fm.messages > 300
    findings: list[str] = []
    kept_after_one_flip: list[tuple[int, int]] = []  # (kept, messages of the mutant)
    for i, (kind, seed) in enumerate(_mutants()):
        path = tmp_path / f"{kind}-{seed}.mcap"
        m = mu.mutate(src, fm, kind, seed, path)
        for command in ("info", "recover", cm.COMMANDS[2 + i % 3]):
            signal.alarm(TIME_LIMIT_S)
            try:
                outcome = cm.run(command, path, tmp_path)
            except Hang:
                findings.append(f"{kind} {seed} {command}: no answer in {TIME_LIMIT_S} s")
                continue
            finally:
                signal.alarm(0)
            findings.extend(
                f"{kind} {seed} ({m.description}) {command}: {p}"
                for p in cm.judge(m, fm, path, outcome, tmp_path)
            )
            if command == "recover" and m.lost_messages is not None and outcome.rc in (0, 3):
                kept = json.loads(outcome.out)["messages_kept"]
                kept_after_one_flip.append((kept, m.messages or fm.messages))
        path.unlink()
    assert not findings, "\n".join(findings[:20])
    # recover on single flipped bits inside a chunk's data: all but that chunk (counted in whole
    # messages: a foreign-looking copy has fewer messages, in chunks no larger than the source's)
    assert len(kept_after_one_flip) >= 20
    largest = max(c.messages for c in fm.chunks)
    assert all(total - largest <= kept < total for kept, total in kept_after_one_flip)
