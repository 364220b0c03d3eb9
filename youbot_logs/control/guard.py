"""The collision guard (``control.guard``): no command whose stopping sweep can touch anything.

Why the seed's safety layer could not promise it: it predicts the *commanded* twist over a fixed
horizon, while the base reaches a command only through its acceleration limits (a stop
commanded at 0.8 m/s still rolls 0.16 m) and keeps turning while its yaw rate decays; and it
only knows the last two seconds of scan hits, so a wall seen earlier and now in the blind sector
behind the base does not exist for it.

The guard checks, before each control period, the command the controller wants and then its
gentler variants (half speed, quarter speed, no turn, turn only, half the translation turned 30,
60 or 90 degrees either way, half the turn the other way with and without half the translation,
a quarter of the translation backwards: the last ones let a base that cut a corner slide along
a door jamb, or free one wedged at an angle), and sends the first whose **stopping sweep** is
clear; braking when none is. The stopping sweep of a command is every pose the simulator itself
would check (:func:`youbot_logs.control.kinematics.substeps`) while the base first follows the
command for one period (through :func:`~youbot_logs.control.kinematics.limit_twist` from its current
twist, exactly as the simulator limits it) and then brakes as hard as the limits allow until it
stands still. It is clear when the base rectangle grown by ``margin`` contains no obstacle point
and overlaps no blocked cell's square (separating axes). The caller passes what is blocked:
recent scan hits, occupied cells (and cells that ever were), and cells never seen that the base
has not itself driven over.

Why that makes a collision impossible (for a static world whose obstacles the scanner sees):
every period the sent command's sweep was clear, so after it the base stands at the start of a
clear braking sweep; if no command is clear at the next period, braking follows exactly that
sweep. Only what the map and the hits do not show could be hit, and the base never moves its
footprint into a cell that was never seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from youbot_logs import _pmath_nb as pmath_nb
from youbot_logs import pmath
from youbot_logs._jitcache import njit
from youbot_logs.config import RobotConfig
from youbot_logs.control.kinematics import (
    MAX_STEP_M,
    MAX_STEP_RAD,
    Twist,
    limit_twist,
    substeps,
)
from youbot_logs.frames import GridSpec

F64 = NDArray[np.float64]
Command = tuple[float, float, float]
Pose = tuple[float, float, float]

SLIDE_DEG = (30.0, -30.0, 60.0, -60.0, 90.0, -90.0)
"""Directions (off the commanded translation) of the half-speed ``"slide"`` candidates: along
the side of a door jamb the commanded direction would clip."""
_SLIDE_TURNS = tuple(pmath.sincos(d * pmath.PI / 180.0) for d in SLIDE_DEG)

MAX_BRAKE_STEPS = 100
"""Braking from any speed the limits allow ends well within this many periods."""


@dataclass(frozen=True)
class GuardResult:
    """The command to send and what the guard did: ``"ok"`` (the command itself), ``"slow"``
    (half or quarter speed), ``"no_turn"``, ``"turn_only"``, ``"slide"`` (half the translation,
    turned by one of :data:`SLIDE_DEG`, no turn), ``"turn_back"`` (half the turn the other way,
    with or without half the translation), ``"back_off"`` (a quarter of the translation
    reversed) or ``"brake"``."""

    command: Command
    action: str
    twist: Twist
    """The twist the base will have after this period (the simulator's limits applied)."""


def stopping_sweep(
    pose: Pose, twist: Twist, command: Command, robot: RobotConfig, dt: float
) -> tuple[F64, Twist]:
    """``(poses (P, 3), twist after the first period)``: ``pose`` itself, then every pose the
    simulator checks while the base follows ``command`` for one period from ``twist`` and then
    brakes to a stop."""
    poses: list[Pose] = [pose]
    first = limit_twist(command, twist, robot, dt)
    cur = pose
    tw = first
    for k in range(MAX_BRAKE_STEPS):
        if k > 0:
            tw = limit_twist((0.0, 0.0, 0.0), tw, robot, dt)
        if tw == (0.0, 0.0, 0.0):
            break
        steps = substeps(cur, tw, dt)
        poses.extend(steps)
        cur = steps[-1]
    return np.asarray(poses, dtype=np.float64), first


TOUCH_MARGIN = 0.01
"""Clearance kept to an obstacle that is already inside the margin at the current pose, m."""


# -- the base's kinematics, compiled (the same operations in the same order as
# youbot_logs.control.kinematics, so the same bits: tests/test_guard.py compares them) ------------


def _wrap_py(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


_wrap = njit()(_wrap_py)


def _limit_py(
    vf: float,
    vl: float,
    w: float,
    cf: float,
    cl: float,
    cw: float,
    lim: F64,
    dt: float,
) -> tuple[float, float, float]:
    """:func:`youbot_logs.control.kinematics.limit_twist`; ``lim`` = (max_speed, max_accel,
    max_yaw_rate, max_yaw_accel)."""
    speed = pmath_nb.hypot(vf, vl)
    if speed > lim[0]:
        scale = lim[0] / speed
        vf, vl = vf * scale, vl * scale
    df, dl = vf - cf, vl - cl
    dv = pmath_nb.hypot(df, dl)
    max_dv = lim[1] * dt
    if dv > max_dv:
        scale = max_dv / dv
        vf, vl = cf + df * scale, cl + dl * scale
    w = min(max(w, -lim[2]), lim[2])
    max_dw = lim[3] * dt
    w = min(max(w, cw - max_dw), cw + max_dw)
    return vf, vl, w


_limit = njit()(_limit_py)


def _integrate_py(
    x: float, y: float, yaw: float, vf: float, vl: float, w: float, dt: float
) -> tuple[float, float, float]:
    """:func:`youbot_logs.control.kinematics.integrate`."""
    th = w * dt
    if abs(th) < 1e-9:
        bx = (vf - vl * th / 2.0) * dt
        by = (vl + vf * th / 2.0) * dt
    else:
        s, c = pmath_nb.sincos(th)
        c1 = 1.0 - c
        bx = (vf * s - vl * c1) / w
        by = (vf * c1 + vl * s) / w
    s, c = pmath_nb.sincos(yaw)
    return (x + c * bx - s * by, y + s * bx + c * by, _wrap(yaw + th))


_integrate = njit()(_integrate_py)


def _sweep_py(
    x: float,
    y: float,
    yaw: float,
    cf: float,
    cl: float,
    cw: float,
    cmd: F64,
    lim: F64,
    dt: float,
    max_step_m: float,
    max_step_rad: float,
) -> tuple[F64, float, float, float]:
    """The stopping sweep (:func:`stopping_sweep`) as ``(poses (P, 3), first twist)``."""
    buf = np.empty((4096, 3))
    buf[0, 0] = x
    buf[0, 1] = y
    buf[0, 2] = yaw
    m = 1
    f0, f1, f2 = _limit(cmd[0], cmd[1], cmd[2], cf, cl, cw, lim, dt)
    t0, t1, t2 = f0, f1, f2
    px, py, pyaw = x, y, yaw
    for k in range(MAX_BRAKE_STEPS):
        if k > 0:
            t0, t1, t2 = _limit(0.0, 0.0, 0.0, t0, t1, t2, lim, dt)
        if t0 == 0.0 and t1 == 0.0 and t2 == 0.0:
            break
        dist = pmath_nb.hypot(t0, t1) * dt
        turn = abs(t2) * dt
        n = max(1, math.ceil(max(dist / max_step_m, turn / max_step_rad)))
        sx, sy, syaw = px, py, pyaw
        for j in range(1, n + 1):
            qx, qy, qyaw = _integrate(sx, sy, syaw, t0, t1, t2, dt * j / n)
            if m < buf.shape[0]:
                buf[m, 0] = qx
                buf[m, 1] = qy
                buf[m, 2] = qyaw
                m += 1
            px, py, pyaw = qx, qy, qyaw
    return buf[:m].copy(), f0, f1, f2


_sweep = njit()(_sweep_py)


def _touches_py(
    dx: float, dy: float, c: float, s: float, hx: float, hy: float, half: float
) -> bool:
    """Whether the axis-aligned square of half side ``half`` (0: a point) centred ``(dx, dy)``
    (world axes) from the base centre overlaps the base rectangle of half sizes ``hx``, ``hy``
    at heading ``(cos, sin) = (c, s)`` (separating axes: the rectangle's and the world's)."""
    bx = abs(c * dx + s * dy)
    by = abs(-s * dx + c * dy)
    ac = abs(c)
    as_ = abs(s)
    spread = half * (ac + as_)
    if bx > hx + spread or by > hy + spread:
        return False
    if half == 0.0:
        return True
    return abs(dx) <= half + hx * ac + hy * as_ and abs(dy) <= half + hx * as_ + hy * ac


_touches = njit()(_touches_py)


def _obstacles_py(
    x0: float,
    y0: float,
    yaw0: float,
    points: F64,
    cells: F64,
    cell_half: float,
    hx: float,
    hy: float,
    margin: float,
    touch: float,
    reach: float,
) -> tuple[F64, F64, F64, F64]:
    """The obstacles within ``reach`` and what each is held to (:func:`_clear_py`): the growth
    of the base rectangle and the half side of the obstacle's square (0 for a point; a cell is
    its square of half side ``cell_half``). An obstacle that already touches at the current
    pose is held to less, so the base can always move away: the rectangle grown by ``touch``,
    or for a cell whose square touches even that, its centre; one inside that too is dropped
    (it lies under the base)."""
    s0, c0 = pmath_nb.sincos(yaw0)
    r2 = reach * reach
    n_pts = points.shape[0]
    n = n_pts + cells.shape[0]
    ox = np.empty(n)
    oy = np.empty(n)
    grow_ = np.empty(n)
    size = np.empty(n)
    m = 0
    for i in range(n):
        if i < n_pts:
            qx = points[i, 0]
            qy = points[i, 1]
        else:
            qx = cells[i - n_pts, 0]
            qy = cells[i - n_pts, 1]
        dx = qx - x0
        dy = qy - y0
        if dx * dx + dy * dy > r2:
            continue
        is_cell = i >= n_pts
        chosen = -1.0
        half = 0.0
        for level in range(3):
            grow = margin if level == 0 else touch
            half = cell_half if (is_cell and level < 2) else 0.0
            if not _touches(dx, dy, c0, s0, hx + grow, hy + grow, half):
                chosen = grow
                break
            if not is_cell and level == 1:
                break
        if chosen < 0.0:
            continue
        ox[m] = qx
        oy[m] = qy
        grow_[m] = chosen
        size[m] = half
        m += 1
    return ox[:m].copy(), oy[:m].copy(), grow_[:m].copy(), size[:m].copy()


_obstacles = njit()(_obstacles_py)


def _clear_py(
    poses: F64,
    ox: F64,
    oy: F64,
    grow: F64,
    size: F64,
    hx: float,
    hy: float,
) -> bool:
    """No obstacle (a point, or a square of half side ``size``) overlaps the base rectangle
    (half sizes ``hx + grow``, ``hy + grow``) at any pose after the first."""
    for k in range(1, poses.shape[0]):
        px = poses[k, 0]
        py = poses[k, 1]
        s, c = pmath_nb.sincos(poses[k, 2])
        for j in range(ox.shape[0]):
            g = grow[j]
            if _touches(ox[j] - px, oy[j] - py, c, s, hx + g, hy + g, size[j]):
                return False
    return True


_clear = njit()(_clear_py)


def _limits(robot: RobotConfig) -> F64:
    return np.array([robot.max_speed, robot.max_accel, robot.max_yaw_rate, robot.max_yaw_accel])


def compiled_sweep(
    pose: Pose, twist: Twist, command: Command, robot: RobotConfig, dt: float
) -> tuple[F64, Twist]:
    """:func:`stopping_sweep`, compiled (the same poses, bit for bit)."""
    out: Any = _sweep(
        float(pose[0]),
        float(pose[1]),
        float(pose[2]),
        float(twist[0]),
        float(twist[1]),
        float(twist[2]),
        np.array(command, dtype=np.float64),
        _limits(robot),
        float(dt),
        MAX_STEP_M,
        MAX_STEP_RAD,
    )
    poses, f0, f1, f2 = out
    return np.asarray(poses, dtype=np.float64), (float(f0), float(f1), float(f2))


def sweep_clear(
    poses: F64,
    points: F64,
    cells: F64,
    cell_size: float,
    hx: float,
    hy: float,
    margin: float,
) -> bool:
    """Whether the sweep ``poses (P, 3)`` (the current pose first) keeps the base rectangle
    (half sizes ``hx``, ``hy``) grown by ``margin`` clear of ``points`` and of the squares of
    side ``cell_size`` round ``cells`` (both ``(N, 2)`` GPS); see :func:`_obstacles_py` for
    what already touches at the current pose."""
    span = 0.0
    if poses.shape[0] > 1:
        d = poses[:, :2] - poses[0, :2]
        span = float(np.max(pmath.hypot_array(d[:, 0], d[:, 1])))
    half = cell_size / 2.0
    reach = span + pmath.hypot(hx + margin, hy + margin) + 1.5 * cell_size + 1e-6
    ox, oy, grow, size = _near(poses[0], points, cells, half, hx, hy, margin, reach)
    return bool(_clear(np.ascontiguousarray(poses), ox, oy, grow, size, hx, hy))


def _near(
    pose: Any,
    points: F64,
    cells: F64,
    cell_half: float,
    hx: float,
    hy: float,
    margin: float,
    reach: float,
) -> tuple[F64, F64, F64, F64]:
    out: Any = _obstacles(
        float(pose[0]),
        float(pose[1]),
        float(pose[2]),
        np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
        np.ascontiguousarray(cells, dtype=np.float64).reshape(-1, 2),
        float(cell_half),
        float(hx),
        float(hy),
        float(margin),
        float(min(TOUCH_MARGIN, margin)),
        float(reach),
    )
    return out  # type: ignore[no-any-return]


def guard_command(
    pose: Pose,
    twist: Twist,
    command: Command,
    points: F64,
    cells: F64,
    *,
    cell_size: float,
    robot: RobotConfig,
    margin: float,
    dt: float,
) -> GuardResult:
    """The first of ``command``, its gentler variants and braking whose stopping sweep is clear
    of ``points`` and ``cells`` (module docstring)."""
    fwd, lat, w = command
    slide = [
        ((0.5 * (c * fwd - s * lat), 0.5 * (s * fwd + c * lat), 0.0), "slide")
        for s, c in _SLIDE_TURNS
    ]
    candidates: tuple[tuple[Command, str], ...] = (
        (command, "ok"),
        ((0.5 * fwd, 0.5 * lat, w), "slow"),
        ((0.25 * fwd, 0.25 * lat, 0.5 * w), "slow"),
        ((fwd, lat, 0.0), "no_turn"),
        ((0.25 * fwd, 0.25 * lat, 0.0), "no_turn"),
        ((0.0, 0.0, w), "turn_only"),
        *slide,
        ((0.5 * fwd, 0.5 * lat, -0.5 * w), "turn_back"),
        ((0.0, 0.0, -0.5 * w), "turn_back"),
        ((-0.25 * fwd, -0.25 * lat, 0.0), "back_off"),
    )
    hx = robot.length / 2.0
    hy = robot.width / 2.0
    half = cell_size / 2.0
    # every sweep stays within this of the current position: one period at the fastest the base
    # can go, then braking from there (plus a period of slack)
    v = robot.max_speed
    span = 2.0 * v * dt + v * v / (2.0 * robot.max_accel)
    reach = span + pmath.hypot(hx + margin, hy + margin) + 1.5 * cell_size + 1e-6
    ox, oy, grow, size = _near(pose, points, cells, half, hx, hy, margin, reach)
    seen: set[Command] = set()
    for cand, action in candidates:
        if cand in seen or (action != "ok" and cand == (0.0, 0.0, 0.0)):
            continue
        seen.add(cand)
        poses, first = compiled_sweep(pose, twist, cand, robot, dt)
        if _clear(poses, ox, oy, grow, size, hx, hy):
            return GuardResult(cand, action, first)
    brake: Command = (0.0, 0.0, 0.0)
    return GuardResult(brake, "brake", limit_twist(brake, twist, robot, dt))


# -- what the guard is given: map cells near the base ------------------------------------------


def _window(n: int, g: float, half: float) -> tuple[int, int]:
    return max(math.floor(g - half) - 1, 0), min(math.floor(g + half) + 2, n)


_window_nb = njit()(_window)


def _mark_py(
    swept: NDArray[np.bool_],
    ox: float,
    oy: float,
    size: float,
    cpm: float,
    x: float,
    y: float,
    yaw: float,
    hx: float,
    hy: float,
    radius: float,
) -> None:
    """Set ``swept`` on the cells whose centre lies inside the rectangle ``(+-hx, +-hy)`` at
    ``(x, y, yaw)`` (``radius < 0``) or within ``radius`` of ``(x, y)``. Cell centres as
    :meth:`GridSpec.cell_to_gps` computes them."""
    h, w = swept.shape
    half = (max(hx, hy, radius) + 0.0) * cpm + 1.0
    gx = ((x - ox) + size / 2.0) * cpm
    gy = ((y - oy) + size / 2.0) * cpm
    iy0, iy1 = _window_nb(h, gy, half)
    ix0, ix1 = _window_nb(w, gx, half)
    s, c = pmath_nb.sincos(yaw)
    for iy in range(iy0, iy1):
        cy = (iy + 0.5) / cpm + oy - size / 2.0
        for ix in range(ix0, ix1):
            cx = (ix + 0.5) / cpm + ox - size / 2.0
            dx = cx - x
            dy = cy - y
            if radius >= 0.0:
                inside = dx * dx + dy * dy <= radius * radius
            else:
                bx = c * dx + s * dy
                by = -s * dx + c * dy
                inside = abs(bx) <= hx and abs(by) <= hy
            if inside:
                swept[iy, ix] = True


_mark = njit()(_mark_py)


def _blocked_py(
    logodds: NDArray[np.int16],
    ever: NDArray[np.bool_],
    swept: NDArray[np.bool_],
    ox: float,
    oy: float,
    size: float,
    cpm: float,
    x: float,
    y: float,
    half_m: float,
) -> F64:
    """Centres (GPS) of the blocked cells within ``half_m`` (per axis) of ``(x, y)``: occupied,
    once occupied (``ever``), or never seen (level 0) and not ``swept``."""
    h, w = logodds.shape
    gx = ((x - ox) + size / 2.0) * cpm
    gy = ((y - oy) + size / 2.0) * cpm
    iy0, iy1 = _window_nb(h, gy, half_m * cpm)
    ix0, ix1 = _window_nb(w, gx, half_m * cpm)
    out = np.empty(((iy1 - iy0) * (ix1 - ix0), 2))
    m = 0
    for iy in range(iy0, iy1):
        for ix in range(ix0, ix1):
            v = logodds[iy, ix]
            if v > 0 or ever[iy, ix] or (v == 0 and not swept[iy, ix]):
                out[m, 0] = (ix + 0.5) / cpm + ox - size / 2.0
                out[m, 1] = (iy + 0.5) / cpm + oy - size / 2.0
                m += 1
    return out[:m].copy()


_blocked = njit()(_blocked_py)


def mark_swept(
    swept: NDArray[np.bool_],
    spec: GridSpec,
    pose: Pose,
    *,
    half_length: float = -1.0,
    half_width: float = -1.0,
    radius: float = -1.0,
) -> None:
    """Mark the cells under the base rectangle at ``pose`` (or, with ``radius``, in the disc
    round it) as driven over (``swept``)."""
    _mark(
        swept,
        float(spec.origin_pos[0]),
        float(spec.origin_pos[1]),
        float(spec.size_m),
        float(spec.cells_per_m),
        float(pose[0]),
        float(pose[1]),
        float(pose[2]),
        float(half_length),
        float(half_width),
        float(radius),
    )


def blocked_cells(
    logodds: NDArray[np.int16],
    ever: NDArray[np.bool_],
    swept: NDArray[np.bool_],
    spec: GridSpec,
    position: tuple[float, float],
    half_m: float,
) -> F64:
    """Centres of the cells the guard treats as obstacles near ``position`` (see
    :func:`_blocked_py`)."""
    out: Any = _blocked(
        logodds,
        ever,
        swept,
        float(spec.origin_pos[0]),
        float(spec.origin_pos[1]),
        float(spec.size_m),
        float(spec.cells_per_m),
        float(position[0]),
        float(position[1]),
        float(half_m),
    )
    return np.asarray(out, dtype=np.float64).reshape(-1, 2)


__all__ = [
    "GuardResult",
    "blocked_cells",
    "compiled_sweep",
    "guard_command",
    "mark_swept",
    "stopping_sweep",
    "sweep_clear",
]
