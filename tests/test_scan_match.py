"""youbot_logs.localization.scan_match on real scans: the reference recording's first scans
make a fine map at their logged (exact) poses; later scans, from a prior displaced by up to
15 cm and 0.08 rad, are matched back to their logged poses."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REFERENCE_LOG

from youbot_logs.config import MappingConfig
from youbot_logs.frames import GridSpec, quaternion_to_yaw, wrap_angle
from youbot_logs.localization import MatchWindow, lookup_table, match
from youbot_logs.log.reader import LogReader
from youbot_logs.mapping import OccupancyGrid

ROOT = Path(__file__).resolve().parents[1]


def _session() -> tuple[list[tuple[float, float, float]], list[np.ndarray], np.ndarray, float]:
    with LogReader(REFERENCE_LOG) as r:
        msgs = list(r.iter_messages(["/scan", "/pose"]))
    poses = {}
    for topic, t, rec in msgs:
        if topic == "/pose":
            p, q = rec.pose.position, rec.pose.orientation
            poses[t] = (p.x, p.y, quaternion_to_yaw(q.x, q.y, q.z, q.w))
    scans = [(t, rec) for topic, t, rec in msgs if topic == "/scan"]
    first = scans[0][1]
    angles = first.angle_min + np.arange(len(first.ranges)) * first.angle_increment
    return (
        [poses[t] for t, _ in scans],
        [np.asarray(s.ranges, dtype=np.float64) for _, s in scans],
        angles,
        float(first.range_max),
    )


POSES, RANGES, ANGLES, RANGE_MAX = _session()
MAPPED = 40


def _map(cells_per_m: int) -> tuple[OccupancyGrid, GridSpec]:
    x0, y0, _ = POSES[0]
    spec = GridSpec((x0, y0), 30.0, cells_per_m)
    cfg = MappingConfig(size_m=30.0, cells_per_m=cells_per_m, p_free=0.4, p_occ=0.9)
    grid = OccupancyGrid(cfg, spec)
    for pose, r in zip(POSES[:MAPPED], RANGES[:MAPPED], strict=True):
        grid.insert_scan(pose, r, ANGLES, RANGE_MAX)
    return grid, spec


def _hits(r: np.ndarray, stride: int = 4) -> np.ndarray:
    ok = np.isfinite(r) & (r < RANGE_MAX)
    pts = np.stack([r[ok] * np.cos(ANGLES[ok]), r[ok] * np.sin(ANGLES[ok])], axis=1)
    return pts[::stride]


def test_displaced_priors_come_back_to_the_logged_pose() -> None:
    grid, spec = _map(20)
    table = lookup_table(grid.classes(), spec, sigma_m=0.05)
    rng = np.random.default_rng(2)
    window = MatchWindow(xy_m=0.2, yaw_rad=0.1, step_m=0.05, step_rad=0.02, levels=3)
    errors = []
    for pose, r in zip(POSES[MAPPED::2], RANGES[MAPPED::2], strict=True):
        x, y, yaw = pose
        prior = (
            x + rng.uniform(-0.15, 0.15),
            y + rng.uniform(-0.15, 0.15),
            yaw + rng.uniform(-0.08, 0.08),
        )
        m = match(table, _hits(r), prior, window)
        assert m.accepted and m.score > m.prior_score
        errors.append((np.hypot(m.x - x, m.y - y), abs(wrap_angle(m.yaw - yaw))))
    e = np.array(errors)
    assert len(e) >= 20
    assert e[:, 0].max() < 0.01, e[:, 0].max()  # 5 cm cells: sub-centimetre
    assert e[:, 1].max() < 0.005, e[:, 1].max()


def test_the_prediction_stays_where_nothing_fits_better() -> None:
    x0, y0, _ = POSES[0]
    spec = GridSpec((x0, y0), 10.0, 20)
    empty = np.full(spec.shape, -1, dtype=np.int8)
    m = match(lookup_table(empty, spec), _hits(RANGES[0]), POSES[0])
    assert not m.accepted and m.pose == POSES[0] and m.score == 0.0


def test_a_match_repeats_to_the_bit() -> None:
    grid, spec = _map(10)
    table = lookup_table(grid.classes(), spec)
    prior = (POSES[50][0] + 0.07, POSES[50][1] - 0.05, POSES[50][2] + 0.03)
    a = match(table, _hits(RANGES[50]), prior)
    b = match(table, _hits(RANGES[50]), prior)
    assert a == b


_ASM = r"""
import json, numba, numpy as np
from youbot_logs.frames import GridSpec
from youbot_logs.localization import _kernels, lookup_table, match
spec = GridSpec((0.0, 0.0), 4.0, 10)
cls = np.full(spec.shape, -1, dtype=np.int8); cls[5, :] = 1
pts = np.array([[0.3, -1.5], [0.0, -1.45], [-0.4, -1.5]])
match(lookup_table(cls, spec), pts, (0.0, 0.0, 0.0))
out = {}
for name, obj in vars(_kernels).items():
    if isinstance(obj, numba.core.registry.CPUDispatcher):
        out[name] = [obj.inspect_asm(s) for s in obj.signatures]
print(json.dumps(out))
"""


def test_no_matcher_kernel_fuses_multiply_add(tmp_path: Path) -> None:
    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip("the machine-code check reads x86-64 assembly")
    from test_pmath import _FMA

    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")
    proc = subprocess.run(
        [sys.executable, "-c", _ASM], capture_output=True, text=True, env=env, cwd=ROOT, timeout=600
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    asm = json.loads(proc.stdout.strip().splitlines()[-1])
    assert sorted(k for k, v in asm.items() if v) == ["coarse", "search", "stamp"]
    for name, listings in asm.items():
        for text in listings:
            assert not _FMA.search(text), f"{name} fuses a multiply-add"
