"""Shared fixtures: short real recordings (pybullet DIRECT, real MCAP files)."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import settings

from youbot_logs.cli import main
from youbot_logs.log.reader import LogReader

RecordFn = Callable[..., Path]

# Property tests draw the same examples on every run, so a red CI is reproducible and never luck;
# `HYPOTHESIS_PROFILE=explore pytest` searches with fresh random examples instead.
settings.register_profile("deterministic", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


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
