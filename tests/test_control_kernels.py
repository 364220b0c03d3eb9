"""The compiled control maths (youbot_logs.control._kernels) gives the bits of the numpy code it
replaced: the seed behaviour's command (pure pursuit, approach speed, omni composition), the safety
layer's choice, the follower's blocked check, and numpy's own sum order."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from youbot_logs import pmath
from youbot_logs.config import ControlConfig
from youbot_logs.control import WaypointFollower, omni_command, pure_pursuit
from youbot_logs.control import _kernels as kn
from youbot_logs.control.safety import safe_command
from youbot_logs.frames import GridSpec
from youbot_logs.planning import segment_free

# --- the numpy code the kernels replace (as it was) ------------------------------------------


def _ref_hits(pose, points, close, length, width, margin):  # type: ignore[no-untyped-def]
    x, y, yaw = pose
    s, c = pmath.sincos(yaw)
    for pts, m in ((points, margin), (close, 0.0)):
        if len(pts) == 0:
            continue
        dx = pts[:, 0] - x
        dy = pts[:, 1] - y
        bx = c * dx + s * dy
        by = -s * dx + c * dy
        hx, hy = length / 2.0 + m, width / 2.0 + m
        if np.any((np.abs(bx) <= hx) & (np.abs(by) <= hy)):
            return True
    return False


def _ref_predict(pose, cmd, t):  # type: ignore[no-untyped-def]
    x, y, yaw = pose
    fwd, lat, w = cmd
    mid = yaw + 0.5 * w * t
    s, c = pmath.sincos(mid)
    return (x + (c * fwd - s * lat) * t, y + (s * fwd + c * lat) * t, yaw + w * t)


def _ref_safe(pose, cmd, points, *, length, width, margin=0.05, horizon=0.2, steps=4):  # type: ignore[no-untyped-def]
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    close = pts[:0]
    if len(pts):
        reach = (
            pmath.hypot(length, width) / 2.0
            + margin
            + horizon * (abs(cmd[0]) + abs(cmd[1]) + 0.5)
            + 0.1
        )
        dx = pts[:, 0] - pose[0]
        dy = pts[:, 1] - pose[1]
        lim = reach * (1.0 + 1e-9) + 1e-12
        box = (np.abs(dx) < lim) & (np.abs(dy) < lim)
        pts, dx, dy = pts[box], dx[box], dy[box]
        pts = pts[pmath.hypot_array(dx, dy) < reach]
        if len(pts):
            x, y, yaw = pose
            s, c = pmath.sincos(yaw)
            bx = c * (pts[:, 0] - x) + s * (pts[:, 1] - y)
            by = -s * (pts[:, 0] - x) + c * (pts[:, 1] - y)
            inside = (np.abs(bx) <= length / 2.0 + margin) & (np.abs(by) <= width / 2.0 + margin)
            close, pts = pts[inside], pts[~inside]
    if len(pts) == 0 and len(close) == 0:
        return cmd, "ok"
    candidates = (
        (cmd, "ok"),
        ((cmd[0], cmd[1], 0.0), "no_turn"),
        ((0.0, 0.0, cmd[2]), "turn_only"),
    )
    for candidate, action in candidates:
        if action != "ok" and candidate == cmd:
            continue
        poses = [_ref_predict(pose, candidate, horizon * k / steps) for k in range(1, steps + 1)]
        if not any(_ref_hits(p, pts, close, length, width, margin) for p in poses):
            return candidate, action
    return (0.0, 0.0, 0.0), "stop"


def _ref_command(f: WaypointFollower, pose: tuple[float, float, float]) -> tuple[float, ...]:
    """SeedBehaviour._command as it was: the numpy functions composed."""
    v, omega, _ = pure_pursuit(pose, f.remaining_path(pose), f.cfg)
    v = min(v, f.speed_limit(pose))
    fwd, lat, yaw_rate = omni_command(pose, f.current, v, omega)
    return (float(fwd), float(lat), float(yaw_rate))


def _bits(values: tuple[float, ...]) -> tuple[str, ...]:
    return tuple(float(v).hex() for v in values)


# --- numpy's sum order ------------------------------------------------------------------------


def test_sum_is_numpys_to_the_bit() -> None:
    rng = np.random.default_rng(5)
    for _ in range(3000):
        n = int(rng.integers(0, kn.PAIRWISE_MAX + 1))
        a = rng.standard_normal(n) * 10.0 ** rng.integers(-6, 7, n)
        assert kn._sum(a, n).hex() == float(np.sum(a)).hex(), n
    z = np.array([-0.0, -0.0, -0.0])
    assert math.copysign(1.0, kn._sum(z, 3)) == math.copysign(1.0, float(np.sum(z)))


@given(st.floats(-1e3, 1e3, allow_nan=False))
@settings(max_examples=300, deadline=None)
def test_wrap_is_pythons(a: float) -> None:
    assert kn._wrap(a).hex() == ((a + math.pi) % (2.0 * math.pi) - math.pi).hex()


# --- the seed's command -----------------------------------------------------------------------

_CFG = ControlConfig()


def _random_case(rng: np.random.Generator) -> tuple[WaypointFollower, tuple[float, float, float]]:
    k = int(rng.integers(1, 14))
    scale = float(10.0 ** rng.uniform(-2, 1))
    path = np.cumsum(rng.standard_normal((k, 2)) * scale, axis=0)
    if k > 2 and rng.random() < 0.2:
        path[1] = path[0]  # a zero-length leg
    if k > 3 and rng.random() < 0.2:
        path[2] = path[1] + (path[1] - path[0])  # collinear legs: ties in the closest point
    f = WaypointFollower(path, _CFG)
    pops = int(rng.integers(0, max(1, k - 1)))
    for _ in range(pops):
        if f.remaining > 0:
            f._prev = f._fifo.popleft()
            f._path = None
    x, y = path[int(rng.integers(0, k))] + rng.standard_normal(2) * scale * rng.random()
    if rng.random() < 0.1 and f.remaining:
        x, y = f.current  # on the FIFO front: no translation
    yaw = float(rng.uniform(-math.pi, math.pi))
    return f, (float(x), float(y), yaw)


def test_drive_command_has_the_bits_of_the_numpy_functions() -> None:
    rng = np.random.default_rng(11)
    for _ in range(4000):
        f, pose = _random_case(rng)
        assert _bits(f.drive_command(pose)) == _bits(_ref_command(f, pose))


def test_drive_command_on_an_empty_fifo_and_a_long_one() -> None:
    f = WaypointFollower(np.array([[0.0, 0.0], [1.0, 0.0]]), _CFG)
    f.update((1.0, 0.0, 0.0))  # goal reached: the FIFO is empty
    assert f.remaining == 0
    pose = (0.9, 0.1, 0.3)
    assert _bits(f.drive_command(pose)) == _bits(_ref_command(f, pose))
    long = np.stack([np.linspace(0, 30, 200), np.sin(np.linspace(0, 9, 200))], axis=1)
    g = WaypointFollower(long, _CFG)  # past PAIRWISE_MAX: the numpy code runs
    pose = (0.2, 0.1, -0.2)
    assert _bits(g.drive_command(pose)) == _bits(_ref_command(g, pose))


# --- the safety layer -------------------------------------------------------------------------


def test_safe_command_chooses_as_the_numpy_code() -> None:
    rng = np.random.default_rng(3)
    length, width = 0.57, 0.36
    seen = set()
    for _ in range(3000):
        n = int(rng.integers(0, 400))
        spread = float(rng.uniform(0.2, 3.0))
        pose = (float(rng.normal()), float(rng.normal()), float(rng.uniform(-4, 4)))
        pts = np.array(pose[:2]) + rng.standard_normal((n, 2)) * spread
        cmd = (
            float(rng.choice([0.0, -0.0, rng.normal()])),
            float(rng.choice([0.0, rng.normal() * 0.3])),
            float(rng.choice([0.0, -0.0, rng.normal()])),
        )
        margin = float(rng.choice([0.0, 0.05, 0.1]))
        got = safe_command(pose, cmd, pts, length=length, width=width, margin=margin)
        want = _ref_safe(pose, cmd, pts, length=length, width=width, margin=margin)
        assert (got.action, _bits(got.command)) == (want[1], _bits(want[0]))
        seen.add(got.action)
    assert seen == {"ok", "no_turn", "turn_only", "stop"}


# --- the follower's blocked check -------------------------------------------------------------


def _ref_blocked(f: WaypointFollower, free, spec, pose, clearance) -> bool:  # type: ignore[no-untyped-def]
    x, y = pose[0], pose[1]
    if not f._fifo:
        return False
    if not segment_free(free, spec, (x, y), f._fifo[0], escape_m=clearance):
        return True
    fifo = list(f._fifo)
    return any(not segment_free(free, spec, a, b) for a, b in itertools.pairwise(fifo))


@pytest.mark.parametrize("seed", range(4))
def test_blocked_as_segment_free(seed: int) -> None:
    rng = np.random.default_rng(seed)
    spec = GridSpec((0.3, -0.7), 10.0, 5)
    free = rng.random(spec.shape) > 0.04
    for _ in range(400):
        k = int(rng.integers(1, 8))
        path = rng.uniform(-5.5, 5.5, (k, 2))
        f = WaypointFollower(path, _CFG)
        pose = (float(path[0, 0] + rng.normal() * 0.2), float(path[0, 1]), 0.0)
        clearance = float(rng.choice([0.0, 0.3, 1.0]))
        got = f.blocked(free, spec, pose, clearance=clearance)
        assert got == _ref_blocked(f, free, spec, pose, clearance)
