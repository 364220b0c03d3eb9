"""A TF buffer for offline use: static and dynamic transforms, chain lookups at a stamp.

Semantics follow tf2:

* every ``TransformStamped`` is an edge ``header.frame_id`` (parent) -> ``child_frame_id``;
  ``/tf_static`` edges hold at every time, ``/tf`` edges are sampled at their header stamps;
* a lookup of ``source`` in ``target`` at a stamp walks the tree between the two frames and
  evaluates every edge of the chain at that same stamp;
* between two samples of an edge: translation interpolated linearly, rotation by spherical
  linear interpolation (slerp, the shorter arc);
* no extrapolation: a stamp before the first or after the last sample of an edge takes that
  sample if it lies within ``timeout`` of it, else the lookup fails
  (:class:`~youbot_logs.errors.TransformError`, one line naming the bag, the edge and the stamp).

Leading ``/`` of frame names are dropped (ROS 1 habit). A child with a second parent keeps its
first one (tf2 would re-parent; bags with that are broken). Maths: only + − × ÷, sqrt and the
portable :mod:`youbot_logs.pmath` functions, so the poses that reach a map are the same bits on
every CPU. A scan's two look-ups (laser and base pose) are one compiled call,
:meth:`TfBuffer.planar_pair`: the same helpers in the same order as :meth:`TfBuffer.lookup`,
hence the same bits, at about a sixth of the cost of one look-up.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable
from numpy.typing import NDArray

import youbot_logs._pmath_nb  # noqa: F401  (registers pmath's kernels with numba)
from youbot_logs import pmath
from youbot_logs._jitcache import njit
from youbot_logs.errors import TransformError

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
"""``(x, y, z, w)``."""


@dataclass(frozen=True)
class Transform:
    """A rigid transform: ``p_parent = R(rotation) p_child + translation``."""

    translation: Vec3 = (0.0, 0.0, 0.0)
    rotation: Quat = (0.0, 0.0, 0.0, 1.0)

    def __mul__(self, other: Transform) -> Transform:
        """``self ∘ other`` (``other`` expressed in ``self``'s child frame)."""
        t, q = _compose(self.translation, self.rotation, other.translation, other.rotation)
        return Transform(t, q)

    def inverse(self) -> Transform:
        t, q = _invert(self.translation, self.rotation)
        return Transform(t, q)

    @property
    def yaw(self) -> float:
        """Heading of the child's x axis projected on the parent's xy plane."""
        return _yaw(self.rotation)

    @property
    def upside_down(self) -> bool:
        """The child's z axis points downwards in the parent (a laser mounted upside down)."""
        return _upside_down(self.rotation)

    def planar(self) -> tuple[float, float, float]:
        """``(x, y, yaw)`` in the parent frame."""
        return (self.translation[0], self.translation[1], self.yaw)


def _yaw(q: Quat) -> float:
    x, y, z, w = q
    return pmath.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _upside_down(q: Quat) -> bool:
    x, y, _z, _w = q
    return 1.0 - 2.0 * (x * x + y * y) < 0.0


def _qmul(a: Quat, b: Quat) -> Quat:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _rotate(q: Quat, v: Vec3) -> Vec3:
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 q_vec × v; v' = v + w t + q_vec × t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def _compose(at: Vec3, aq: Quat, bt: Vec3, bq: Quat) -> tuple[Vec3, Quat]:
    """``(at, aq) ∘ (bt, bq)``: translation and rotation of the product."""
    t = _rotate(aq, bt)
    return (at[0] + t[0], at[1] + t[1], at[2] + t[2]), _qmul(aq, bq)


def _invert(t: Vec3, q: Quat) -> tuple[Vec3, Quat]:
    x, y, z, w = q
    conj = (-x, -y, -z, w)
    r = _rotate(conj, t)
    return (-r[0], -r[1], -r[2]), conj


def _normalized(q: Quat) -> Quat:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not n > 0.0 or not math.isfinite(n):
        return (0.0, 0.0, 0.0, 1.0)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def slerp(a: Quat, b: Quat, t: float) -> Quat:
    """Spherical linear interpolation from ``a`` (t = 0) to ``b`` (t = 1), the shorter arc."""
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    if d < 0.0:
        b = (-b[0], -b[1], -b[2], -b[3])
        d = -d
    if d > 0.9999995:  # nearly equal: normalized linear interpolation
        s0, s1 = 1.0 - t, t
    else:
        c = 1.0 - d * d
        theta = pmath.atan2(math.sqrt(c if c > 0.0 else 0.0), d)  # max(0.0, c), NaN -> 0.0
        sin_theta = pmath.sin(theta)
        s0 = pmath.sin((1.0 - t) * theta) / sin_theta
        s1 = pmath.sin(t * theta) / sin_theta
    return _normalized(
        (s0 * a[0] + s1 * b[0], s0 * a[1] + s1 * b[1], s0 * a[2] + s1 * b[2], s0 * a[3] + s1 * b[3])
    )


def interpolate(a: Transform, b: Transform, t: float) -> Transform:
    """tf2's interpolation: translation linear, rotation slerp; ``t`` in [0, 1]."""
    return Transform(_lerp(a.translation, b.translation, t), slerp(a.rotation, b.rotation, t))


def _lerp(ta: Vec3, tb: Vec3, t: float) -> Vec3:
    return (
        ta[0] + (tb[0] - ta[0]) * t,
        ta[1] + (tb[1] - ta[1]) * t,
        ta[2] + (tb[2] - ta[2]) * t,
    )


def frame_name(name: str) -> str:
    """A frame id as tf2 compares it (without a leading ``/``)."""
    return name.lstrip("/")


# -- compiled chains ------------------------------------------------------------------------------
#
# A scan needs two look-ups at its stamp (the laser's pose and the base's, both in the fixed
# frame). :meth:`TfBuffer.planar_pair` makes both in one compiled call with the very helpers
# above (_compose, _invert, _lerp, slerp, _normalized, _yaw: registered with numba, so the same
# source runs in Python and compiled; no fastmath, so no FMA) in the order of
# :meth:`TfBuffer.lookup`: the same bits. Anything the compiled path does not decide (a stamp
# outside a link's samples beyond the timeout, stamps too far apart for an exact division) is
# handed back to :meth:`TfBuffer.lookup`, which raises or answers as always.

_EXACT_NS = 1 << 53
"""Differences of stamps up to this are exact as floats (tf2's ``t`` is then the same)."""


def _sample(
    stamps: NDArray[np.int64],
    vals: NDArray[np.float64],
    lo: int,
    hi: int,
    stamp: int,
    timeout: int,
    out: NDArray[np.float64],
    at: int,
) -> bool:
    """:meth:`_Edge.at` on the samples ``lo:hi`` into ``out[at:at + 7]``; False: not decided."""
    a, b = lo, hi  # searchsorted(side="right") - 1
    while a < b:
        mid = (a + b) // 2
        if stamps[mid] <= stamp:
            a = mid + 1
        else:
            b = mid
    i = a - 1
    if i < lo or i >= hi - 1:
        k = lo if i < lo else hi - 1
        if (stamps[k] - stamp if i < lo else stamp - stamps[k]) > timeout:
            return False
        for j in range(7):
            out[at + j] = vals[k, j]
        return True
    s0, s1 = stamps[i], stamps[i + 1]
    if s1 - s0 > _EXACT_NS:
        return False
    t = (stamp - s0) / (s1 - s0)
    v0, v1 = vals[i], vals[i + 1]
    tr = _lerp((v0[0], v0[1], v0[2]), (v1[0], v1[1], v1[2]), t)
    q = slerp((v0[3], v0[4], v0[5], v0[6]), (v1[3], v1[4], v1[5], v1[6]), t)
    out[at], out[at + 1], out[at + 2] = tr
    out[at + 3], out[at + 4], out[at + 5], out[at + 6] = q
    return True


def _chain_at(
    rows: NDArray[np.float64], prog: NDArray[np.int64], s0: int, s1: int, t0: int, t1: int
) -> tuple[Vec3, Quat]:
    """:meth:`TfBuffer.lookup` from the links' values: ``prog[s0:s1]`` (source side) and
    ``prog[t0:t1]`` (target side) are rows of ``rows``, from the common ancestor down."""
    tt, tq = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
    for k in range(s0, s1):
        r = rows[prog[k]]
        tt, tq = _compose(tt, tq, (r[0], r[1], r[2]), (r[3], r[4], r[5], r[6]))
    ct, cq = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
    for k in range(t0, t1):
        r = rows[prog[k]]
        ct, cq = _compose(ct, cq, (r[0], r[1], r[2]), (r[3], r[4], r[5], r[6]))
    it, iq = _invert(ct, cq)
    return _compose(it, iq, tt, tq)


def _planar_pair_py(
    stamp: int,
    timeout: int,
    stamps: NDArray[np.int64],
    rows: NDArray[np.float64],
    prog: NDArray[np.int64],
) -> tuple[bool, float, float, float, float, float, float, bool]:
    """Two look-ups at ``stamp`` (a :class:`_Plan`): decided, the source's ``(x, y, yaw)``, the
    other frame's, and whether the source is upside down (returned, not written: the GIL is
    kept during the call, so a plan's scratch rows are never shared with another thread). ``rows``
    holds the static links first, then a row per dynamic link (written here from its samples,
    ``rows[prog[0]:]``; those of dynamic link ``e`` are ``prog[2 + e]:prog[3 + e]`` of
    ``stamps`` and of ``rows``, after the links' rows). False: not decided."""
    first, n = prog[0], prog[1]
    for e in range(n):
        at = first + e
        lo, hi = prog[2 + e], prog[3 + e]
        if not _sample(stamps, rows, lo, hi, stamp, timeout, rows[at], 0):
            return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    b = 3 + n
    t1, q1 = _chain_at(rows, prog, prog[b], prog[b + 1], prog[b + 1], prog[b + 2])
    t2, q2 = _chain_at(rows, prog, prog[b + 2], prog[b + 3], prog[b + 3], prog[b + 4])
    return True, t1[0], t1[1], _yaw(q1), t2[0], t2[1], _yaw(q2), _upside_down(q1)


for _fn in (_qmul, _rotate, _compose, _invert, _normalized, slerp, _lerp, _yaw, _upside_down):
    register_jitable(_fn)
register_jitable(_sample)
register_jitable(_chain_at)
# the GIL is kept: a plan's rows are its scratch space
_planar_pair: Callable[..., tuple[bool, float, float, float, float, float, float, bool]] = njit()(
    _planar_pair_py
)

_STAMP_LIMIT = 1 << 62
"""Stamps and timeouts the compiled path takes (int64 in numba; header stamps are far below)."""


class _Plan:
    """Two chains from one target frame (:meth:`TfBuffer.planar_pair`), laid out for
    :func:`_planar_pair_py`: the static links' rows, a row per dynamic link, every dynamic
    link's samples (copies of its arrays), the steps of the chains."""

    __slots__ = ("prog", "rows", "stamps")

    def __init__(self, tf: TfBuffer, chains: Sequence[tuple[list[Link], list[Link]]]) -> None:
        statics: dict[str, int] = {}
        dynamic: dict[str, int] = {}
        static_rows: list[Transform] = []
        for up_s, up_t in chains:
            for link in (*up_s, *up_t):
                if not link.static:
                    dynamic.setdefault(link.child, len(dynamic))
                elif link.child not in statics:
                    statics[link.child] = len(static_rows)
                    static_rows.append(tf._static[link.child][1])
        for t in static_rows:  # Python numbers: float64 in the kernel is what lookup computes
            if not all(isinstance(v, (float, int)) for v in (*t.translation, *t.rotation)):
                raise TypeError("a static transform of other numbers (lookup decides)")
        n_s, n_d = len(static_rows), len(dynamic)
        edges = [tf._dynamic[child]._arrays() for child in dynamic]
        total = n_s + n_d + sum(int(st.size) for st, _v in edges)
        self.rows = np.zeros((total, 7), dtype=np.float64)
        self.stamps = np.zeros(total, dtype=np.int64)
        for k, t in enumerate(static_rows):
            self.rows[k] = (*t.translation, *t.rotation)
        offsets = []
        at = n_s + n_d
        for st, v in edges:
            offsets.append(at)
            self.rows[at : at + st.size] = v
            self.stamps[at : at + st.size] = st
            at += int(st.size)
        offsets.append(at)
        steps: list[int] = []
        bounds: list[int] = []
        head = 2 + len(offsets) + 5
        for up_s, up_t in chains:
            for part in (up_s, up_t):
                bounds.append(head + len(steps))
                steps.extend(
                    statics[lk.child] if lk.static else n_s + dynamic[lk.child]
                    for lk in reversed(part)
                )
        bounds.append(head + len(steps))
        self.prog = np.array([n_s, n_d, *offsets, *bounds, *steps], dtype=np.int64)


class _Edge:
    """The samples of one dynamic edge: gathered in blocks of arrays (64 bytes a sample, not a
    Python tuple each), sorted by stamp on first use."""

    __slots__ = ("_blocks", "_count", "_rows", "_stamps", "_values", "parent")

    BLOCK = 4096

    def __init__(self, parent: str) -> None:
        self.parent = parent
        self._rows: list[tuple[int, float, float, float, float, float, float, float]] = []
        self._blocks: list[tuple[NDArray[np.int64], NDArray[np.float64]]] = []
        self._stamps: NDArray[np.int64] | None = None
        self._values: NDArray[np.float64] | None = None
        self._count = 0

    def add(self, stamp_ns: int, t: Transform) -> None:
        # kept with the rotation normalized (once here, not at every look-up of the sample)
        self._rows.append((stamp_ns, *t.translation, *_normalized(t.rotation)))
        self._count += 1
        if len(self._rows) >= self.BLOCK:
            self._block()

    def _block(self) -> None:
        rows = self._rows
        if rows:
            stamps = np.array([r[0] for r in rows], dtype=np.int64)
            values = np.array([r[1:] for r in rows], dtype=np.float64).reshape(-1, 7)
            self._blocks.append((stamps, values))
            self._rows = []

    def _arrays(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        if self._rows or self._blocks or self._stamps is None or self._values is None:
            self._block()
            parts = self._blocks
            if self._stamps is not None and self._values is not None:
                parts = [(self._stamps, self._values), *parts]
            self._blocks = []
            stamps = np.concatenate([p[0] for p in parts])
            values = np.concatenate([p[1] for p in parts])
            order = np.argsort(stamps, kind="stable")
            stamps, values = stamps[order], values[order]
            # equal stamps: the last sample received wins
            keep = np.ones(stamps.size, dtype=np.bool_)
            if stamps.size > 1:
                keep[:-1] = stamps[1:] != stamps[:-1]
            self._stamps, self._values = stamps[keep], values[keep]
        return self._stamps, self._values

    def span(self) -> tuple[int, int]:
        stamps, _ = self._arrays()
        return int(stamps[0]), int(stamps[-1])

    @property
    def count(self) -> int:
        return self._count

    def at(self, stamp_ns: int, timeout_ns: int) -> Transform | None:
        stamps, values = self._arrays()
        n = stamps.size
        i = int(np.searchsorted(stamps, stamp_ns, side="right")) - 1
        if i < 0:
            return _row(values[0]) if stamps[0] - stamp_ns <= timeout_ns else None
        if i >= n - 1:
            return _row(values[n - 1]) if stamp_ns - stamps[n - 1] <= timeout_ns else None
        s0, s1 = int(stamps[i]), int(stamps[i + 1])
        t = (stamp_ns - s0) / (s1 - s0)
        return interpolate(_row(values[i]), _row(values[i + 1]), t)


def _row(v: NDArray[np.float64]) -> Transform:
    """A stored sample (its rotation normalized when it was added)."""
    a = v.tolist()
    return Transform((a[0], a[1], a[2]), (a[3], a[4], a[5], a[6]))


@dataclass(frozen=True)
class Link:
    """One edge of a chain: the child frame, its parent, and whether it is static."""

    parent: str
    child: str
    static: bool


class TfBuffer:
    """Static and dynamic transforms of a bag (module docstring); ``source`` names the bag in
    error messages."""

    def __init__(self, source: str = "bag") -> None:
        self.source = source
        self._static: dict[str, tuple[str, Transform]] = {}
        self._dynamic: dict[str, _Edge] = {}
        self._chains: dict[tuple[str, str], tuple[list[Link], list[Link]]] = {}
        self._last: dict[str, tuple[int, int, Transform]] = {}
        """Per dynamic edge, its last look-up (a scan's laser and base share the stamp)."""
        self._plans: dict[tuple[str, str, str], _Plan | None] = {}

    # -- filling -------------------------------------------------------------------------------

    def add(self, parent: str, child: str, stamp_ns: int, t: Transform, *, static: bool) -> None:
        """One transform ``parent -> child`` (sampled at ``stamp_ns`` unless ``static``)."""
        parent, child = frame_name(parent), frame_name(child)
        if not parent or not child or parent == child:
            return
        if child in self._static or child in self._dynamic:
            known = self._static[child][0] if child in self._static else self._dynamic[child].parent
            if known != parent:
                return
        self._chains.clear()
        self._last.clear()
        self._plans.clear()
        if static:
            self._static[child] = (parent, t)
            return
        edge = self._dynamic.get(child)
        if edge is None:
            edge = self._dynamic[child] = _Edge(parent)
        edge.add(stamp_ns, t)

    def add_message(self, transforms: Iterable[object], *, static: bool) -> None:
        """The ``transforms`` of a ``tf2_msgs/TFMessage`` record (project records)."""
        for ts in transforms:
            tr = ts.transform  # type: ignore[attr-defined]
            h = ts.header  # type: ignore[attr-defined]
            t = Transform(
                (tr.translation.x, tr.translation.y, tr.translation.z),
                _normalized((tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w)),
            )
            self.add(h.frame_id, ts.child_frame_id, h.stamp.to_ns(), t, static=static)  # type: ignore[attr-defined]

    # -- queries -------------------------------------------------------------------------------

    @property
    def frames(self) -> frozenset[str]:
        out: set[str] = set()
        for child, (parent, _t) in self._static.items():
            out.update((child, parent))
        for child, edge in self._dynamic.items():
            out.update((child, edge.parent))
        return frozenset(out)

    def parent(self, frame: str) -> str | None:
        frame = frame_name(frame)
        if frame in self._static:
            return self._static[frame][0]
        edge = self._dynamic.get(frame)
        return edge.parent if edge is not None else None

    def static_parent(self, frame: str) -> str | None:
        """The parent of ``frame`` when it hangs from a static transform."""
        got = self._static.get(frame_name(frame))
        return got[0] if got is not None else None

    def static_links(self) -> list[tuple[str, str]]:
        """``(parent, child)`` of every static edge."""
        return [(p, c) for c, (p, _t) in sorted(self._static.items())]

    def dynamic_edges(self) -> list[tuple[str, str, int]]:
        """``(parent, child, samples)`` of every dynamic edge."""
        return [(e.parent, c, e.count) for c, e in sorted(self._dynamic.items())]

    def _ancestors(self, frame: str) -> list[Link]:
        out: list[Link] = []
        seen = {frame}
        while True:
            if frame in self._static:
                parent, static = self._static[frame][0], True
            elif frame in self._dynamic:
                parent, static = self._dynamic[frame].parent, False
            else:
                return out
            if parent in seen:  # a loop: stop there
                return out
            out.append(Link(parent, frame, static))
            seen.add(parent)
            frame = parent

    def chain(self, target: str, source: str) -> tuple[list[Link], list[Link]]:
        """The links from ``source`` up to the common ancestor, and from ``target`` up to it.

        Raises :class:`TransformError` for an unknown frame or frames in separate trees.
        """
        target, source = frame_name(target), frame_name(source)
        key = (target, source)
        got = self._chains.get(key)
        if got is not None:
            return got
        frames = self.frames
        for f in (target, source):
            if f not in frames:
                have = ", ".join(sorted(frames)) or "none"
                raise TransformError(
                    f"{self.source}: frame {f!r} does not exist in /tf or /tf_static "
                    f"(frames: {have})"
                )
        up_s = self._ancestors(source)
        up_t = self._ancestors(target)
        path_s = [source] + [lk.parent for lk in up_s]
        path_t = [target] + [lk.parent for lk in up_t]
        common = next((f for f in path_s if f in set(path_t)), None)
        if common is None:
            raise TransformError(
                f"{self.source}: no TF path between {source!r} (root {path_s[-1]!r}) and "
                f"{target!r} (root {path_t[-1]!r}): they are in separate trees"
            )
        result = (up_s[: path_s.index(common)], up_t[: path_t.index(common)])
        self._chains[key] = result
        return result

    def _edge(self, link: Link, stamp_ns: int, timeout_ns: int) -> Transform:
        if link.static:
            return self._static[link.child][1]
        memo = self._last.get(link.child)
        if memo is not None and memo[0] == stamp_ns and memo[1] == timeout_ns:
            return memo[2]
        edge = self._dynamic[link.child]
        got = edge.at(stamp_ns, timeout_ns)
        if got is not None:
            self._last[link.child] = (stamp_ns, timeout_ns, got)
        if got is None:
            first, last = edge.span()
            raise TransformError(
                f"{self.source}: no transform {link.parent} -> {link.child} at "
                f"{stamp_ns / 1e9:.3f} s within the transform timeout of {timeout_ns / 1e9:g} s "
                f"(samples from {first / 1e9:.3f} s to {last / 1e9:.3f} s)"
            )
        return got

    def lookup(self, target: str, source: str, stamp_ns: int, timeout_ns: int = 0) -> Transform:
        """The pose of ``source`` in ``target`` at ``stamp_ns`` (``p_target = T p_source``)."""
        up_s, up_t = self.chain(target, source)
        to_common = Transform()
        for link in reversed(up_s):
            to_common = to_common * self._edge(link, stamp_ns, timeout_ns)
        t_common = Transform()
        for link in reversed(up_t):
            t_common = t_common * self._edge(link, stamp_ns, timeout_ns)
        return t_common.inverse() * to_common

    def planar_pair(
        self, target: str, source: str, other: str, stamp_ns: int, timeout_ns: int = 0
    ) -> tuple[tuple[float, float, float], tuple[float, float, float], bool]:
        """``(x, y, yaw)`` of ``source`` and of ``other`` in ``target`` at ``stamp_ns``, and
        whether ``source`` is upside down: ``lookup(target, source, ...).planar()``,
        ``lookup(target, other, ...).planar()`` and ``.upside_down``, the same bits (and the
        same errors), in one compiled call (a scan's laser and base poses)."""
        key = (target, source, other)
        if key in self._plans:
            plan = self._plans[key]
        else:
            try:
                plan = _Plan(self, (self.chain(target, source), self.chain(target, other)))
            except (TransformError, TypeError):
                plan = None  # lookup raises or answers, as always
            self._plans[key] = plan
        if (
            plan is not None
            and -_STAMP_LIMIT < stamp_ns < _STAMP_LIMIT
            and 0 <= timeout_ns < _STAMP_LIMIT
        ):
            ok, x1, y1, yaw1, x2, y2, yaw2, flipped = _planar_pair(
                stamp_ns, timeout_ns, plan.stamps, plan.rows, plan.prog
            )
            if ok:
                return (x1, y1, yaw1), (x2, y2, yaw2), flipped
        a = self.lookup(target, source, stamp_ns, timeout_ns)
        b = a if other == source else self.lookup(target, other, stamp_ns, timeout_ns)
        return a.planar(), b.planar(), a.upside_down

    def can_lookup(self, target: str, source: str, stamp_ns: int, timeout_ns: int = 0) -> bool:
        try:
            self.lookup(target, source, stamp_ns, timeout_ns)
        except TransformError:
            return False
        return True


__all__ = ["Link", "TfBuffer", "Transform", "frame_name", "interpolate", "slerp"]
