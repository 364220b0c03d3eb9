"""Shared fixtures: short real recordings (pybullet DIRECT, real MCAP files)."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings

from youbot_logs.cli import main
from youbot_logs.log.reader import LogReader

RecordFn = Callable[..., Path]

TESTS = Path(__file__).resolve().parent
REFERENCE_LOG = TESTS / "data" / "house_seed0_10s.mcap"
"""The reference session: ``youbot-logs record --duration 10 --seed 0``, recorded once."""
GOLDEN_FILE = TESTS / "golden" / "record_house_seed0_10s.json"

# Property tests draw the same examples on every run, so a red CI is reproducible and never luck;
# `HYPOTHESIS_PROFILE=explore pytest` searches with fresh random examples instead.
settings.register_profile("deterministic", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


def _children_start_with_default_stop_signals() -> None:
    """A suite started as a background job of a script (SIGINT ignored) or under ``nohup``
    (SIGHUP ignored) would hand those dispositions to every command it starts, and the tests
    that stop a command with Ctrl-C or a hangup would see it ignore them. A handler, unlike
    ``SIG_IGN``, is not inherited across ``exec``: with one here the commands start with the
    default action, and the suite itself still stops on Ctrl-C and outlives a hangup."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGHUP) is signal.SIG_IGN:
        signal.signal(signal.SIGHUP, lambda *_: None)


_children_start_with_default_stop_signals()


def foxglove_check_tool() -> Path:
    """The shared foxglove-check script: ``$FOXGLOVE_CHECK``, else ``../shared`` beside this
    checkout, else the workplace's ``/work/shared`` (a CI clone may live anywhere)."""
    candidates = [
        Path(os.environ["FOXGLOVE_CHECK"]) if os.environ.get("FOXGLOVE_CHECK") else None,
        Path(__file__).resolve().parents[2] / "shared" / "tools" / "foxglove-check" / "check",
        Path("/work/shared/tools/foxglove-check/check"),
    ]
    for c in candidates:
        if c is not None and c.exists():
            return c
    return Path("/work/shared/tools/foxglove-check/check")


def record(path: Path, *extra: str, duration: float = 20.0, seed: int = 0) -> Path:
    """Run ``youbot-logs record`` in-process; returns the log path."""
    args = ["record", "-o", str(path), "--duration", str(duration), "--seed", str(seed)]
    rc = main([*args, "--quiet", "--force", *extra])
    assert rc == 0
    return path


def cut_log(src: Path, dst: Path, fraction: float = 0.6) -> Path:
    """A copy of ``src`` truncated to ``fraction`` of its bytes (a killed or cut recording)."""
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * fraction)])
    return dst


def message_digest(path: Path) -> str:
    """sha256 over every message's topic, log time and bytes, in file order."""
    h = hashlib.sha256()
    with LogReader(path) as r:
        for raw in r.iter_raw():
            h.update(raw.topic.encode())
            h.update(raw.log_time_ns.to_bytes(8, "little"))
            h.update(bytes(raw.data))
    return h.hexdigest()


def topic_digests(path: Path) -> dict[str, dict[str, Any]]:
    """Per topic: message count and sha256 over its messages' log times and bytes, in file
    order (the golden file keeps these, so a mismatch says which topics parted)."""
    hashes: dict[str, Any] = {}
    counts: dict[str, int] = {}
    with LogReader(path) as r:
        for raw in r.iter_raw():
            h = hashes.setdefault(raw.topic, hashlib.sha256())
            h.update(raw.log_time_ns.to_bytes(8, "little"))
            h.update(bytes(raw.data))
            counts[raw.topic] = counts.get(raw.topic, 0) + 1
    return {t: {"count": counts[t], "sha256": hashes[t].hexdigest()} for t in sorted(hashes)}


def first_difference(a: Path, b: Path) -> str | None:
    """Where the message streams of two logs first part: ``None`` when every message (topic,
    log time, bytes) is the same, else one line naming the topic, its message number on that
    topic, the log time and the first differing byte."""
    seen: dict[str, int] = {}
    with LogReader(a) as ra, LogReader(b) as rb:
        for k, (ma, mb) in enumerate(itertools.zip_longest(ra.iter_raw(), rb.iter_raw())):
            if ma is None or mb is None:
                short = a if ma is None else b
                return f"{short.name} ends after {k} messages, the other goes on"
            n = seen.get(ma.topic, 0)
            if (ma.topic, ma.log_time_ns) != (mb.topic, mb.log_time_ns):
                return (
                    f"message {k}: {ma.topic} at {ma.log_time_ns * 1e-9:.3f} s in {a.name}, "
                    f"{mb.topic} at {mb.log_time_ns * 1e-9:.3f} s in {b.name}"
                )
            da, db = bytes(ma.data), bytes(mb.data)
            if da != db:
                at = next(
                    (i for i, (x, y) in enumerate(zip(da, db, strict=False)) if x != y), len(da)
                )
                return (
                    f"{ma.topic} message #{n} (log time {ma.log_time_ns * 1e-9:.3f} s) differs "
                    f"from byte {at} on ({len(da)} vs {len(db)} bytes)"
                )
            seen[ma.topic] = n + 1
    return None


def golden() -> dict[str, Any]:
    """The golden digests of the reference session (tests/golden/make_golden.py writes them)."""
    out: dict[str, Any] = json.loads(GOLDEN_FILE.read_text())
    return out


def golden_mismatch(path: Path) -> str | None:
    """``None`` when ``path`` holds the golden session's messages, else one line saying which
    topics parted and where their first message differs from the reference log."""
    g = golden()
    if message_digest(path) == g["digest"]:
        return None
    mine = topic_digests(path)
    parted = [t for t in sorted(set(mine) | set(g["topics"])) if mine.get(t) != g["topics"].get(t)]
    where = first_difference(REFERENCE_LOG, path)
    return (
        f"{path.name} differs from the golden session ({g['command']}) on "
        f"{', '.join(parted)}; first difference: {where}. If the change is intended, "
        "re-record with python tests/golden/make_golden.py"
    )


def assert_golden(path: Path) -> None:
    """Fail with :func:`golden_mismatch`'s line unless ``path`` is the golden session."""
    problem = golden_mismatch(path)
    if problem is not None:
        pytest.fail(problem, pytrace=False)


def run_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, Any]:
    """Run the CLI with ``--json``; returns the exit code and the parsed object."""
    capsys.readouterr()
    rc = main(argv)
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1, out
    return rc, json.loads(lines[0])


@pytest.fixture(scope="session")
def house_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 40 s recording on the TRS house, seed 0 (shared, read-only)."""
    return record(tmp_path_factory.mktemp("house") / "house.mcap", duration=40.0)


@pytest.fixture(scope="session")
def realistic_robust_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 10 s recording of the robust stack with an EKF in the realistic world, on the TRS
    house (shared, read-only)."""
    return record(
        tmp_path_factory.mktemp("realistic") / "robust.mcap",
        "--world",
        "realistic",
        "--preset",
        "robust",
        "--set",
        "localization.kind=ekf",
        duration=10.0,
    )


def assert_insertions_agree(
    cfg: Any,
    scans: list[tuple[tuple[float, float, float], Any]],
    angles: Any,
    max_range: float,
    off: dict[str, Any],
    widen: bool = False,
) -> None:
    """The scans inserted one by one into ``cfg``'s map equal the reference's map and the batch
    feed's (1 and 2 bands; ``widen``: the feed gets the ranges through float32, as a replay
    decodes them), and the map with the mapping values ``off`` differs (the keys under test do
    something on these scans)."""
    import dataclasses

    import numpy as np

    from youbot_logs import stack
    from youbot_logs.mapping.reference import insert_scan_reference

    one = stack.new_map(cfg, (0.0, 0.0))
    ref = one.logodds.copy()
    for pose, r in scans:
        one.insert_scan(pose, r, angles, max_range)
        ref = insert_scan_reference(ref, cfg.mapping, one.spec, pose, r, angles, max_range)
    assert np.array_equal(one.logodds, ref)
    for bands in (1, 2):
        fed = stack.new_map(cfg, (0.0, 0.0))
        feed = stack.MapFeed(fed, background=True, bands=bands)
        for i, (pose, r) in enumerate(scans):
            feed.add(
                pose, r.astype(np.float32).astype(np.float64) if widen else r, angles, max_range, i
            )
        feed.drain()
        feed.close()
        assert np.array_equal(fed.logodds, one.logodds)
        assert fed.scans_inserted == one.scans_inserted == len(scans)
    plain_cfg = dataclasses.replace(cfg, mapping=dataclasses.replace(cfg.mapping, **off))
    plain = stack.new_map(plain_cfg, (0.0, 0.0))
    for pose, r in scans:
        plain.insert_scan(pose, r, angles, max_range)
    assert not np.array_equal(plain.logodds, one.logodds)
