"""The compiled placement of a scan (:meth:`TfBuffer.planar_pair`, one call for the laser and
the base pose) against the plain look-ups it replaces (:meth:`TfBuffer.lookup`): the same bits at
every stamp (on samples, between them, at the edges, beyond the timeout), the same errors, the
same laser flip; and its machine code free of fused multiply-adds."""

from __future__ import annotations

import json
import math
import os
import platform
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bag_world import bag

from youbot_logs.bag import RemapOptions, open_bag
from youbot_logs.bag.remap import PlacedScan, load_transforms, place, placed_scans, usable_rays
from youbot_logs.bag.tf import TfBuffer, Transform
from youbot_logs.errors import TransformError

S = 1_000_000_000
ROOT = Path(__file__).resolve().parents[1]


def _bits(*values: object) -> list[int]:
    flat: list[float] = []
    for v in values:
        flat.extend(v if isinstance(v, tuple) else (v,))  # type: ignore[arg-type]
    return np.array(flat, dtype=np.float64).view(np.int64).tolist()


def _quat(rng: np.random.Generator, big: bool) -> tuple[float, float, float, float]:
    """A rotation: a small tilt around a yaw, or anything (``big``); its sign at random
    (slerp's shorter arc) and not quite normalized."""
    if big:
        q = rng.normal(size=4)
    else:
        yaw = rng.uniform(-math.pi, math.pi)
        q = np.array(
            [rng.normal(0, 0.02), rng.normal(0, 0.02), math.sin(yaw / 2), math.cos(yaw / 2)]
        )
    q = q / np.linalg.norm(q) * rng.uniform(0.999, 1.001) * rng.choice([-1.0, 1.0])
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _tree(seed: int) -> tuple[TfBuffer, list[int]]:
    """map -> odom (dynamic, 2 Hz) -> base (dynamic, irregular ~30 Hz) -> mast (static,
    tilted) -> laser (static) and -> flipped (static, upside down); base -> wheel (dynamic);
    world -> map (static). The stamps of the base samples."""
    rng = np.random.default_rng(seed)
    tf = TfBuffer("fast.bag")
    t0 = 1_700_000_000 * S
    for k in range(21):
        tr = (float(rng.normal()), float(rng.normal()), 0.0)
        tf.add("map", "odom", t0 + k * S // 2, Transform(tr, _quat(rng, False)), static=False)
    stamps = sorted(set((t0 + rng.integers(0, 10 * S, size=300)).tolist()))
    for k, st in enumerate(stamps):
        tr = (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)), float(rng.normal(0, 0.01)))
        q = _quat(rng, big=k % 7 == 0)  # now and then a large turn (the slerp branch)
        if k % 11 == 0 and k:
            q = tf.lookup("odom", "base", stamps[k - 1]).rotation  # equal: the nlerp branch
        tf.add("odom", "base", st, Transform(tr, q), static=False)
    for st in range(t0, t0 + 10 * S, S // 10):
        tf.add("base", "wheel", st, Transform((0.0, 0.2, 0.0), _quat(rng, True)), static=False)
    tf.add("base", "mast", 0, Transform((0.1, -0.02, 0.3), _quat(rng, True)), static=True)
    tf.add("mast", "laser", 0, Transform((0.05, 0.0, 0.1), _quat(rng, False)), static=True)
    tf.add("mast", "flipped", 0, Transform((0, 0, 0), (1.0, 0.0, 0.0, 0.0)), static=True)
    tf.add("world", "map", 0, Transform((3.0, -2.0, 0.0), _quat(rng, False)), static=True)
    return tf, stamps


def _stamps(samples: list[int], rng: np.random.Generator) -> list[int]:
    """On every sample, between samples, 1 ns around them, and outside the span."""
    lo, hi = samples[0], samples[-1]
    out = list(samples)
    out += [s + d for s in samples[::5] for d in (-1, 1)]
    out += rng.integers(lo, hi, size=400).tolist()
    out += [lo - S // 20, lo - S // 5, lo - 1, hi + 1, hi + S // 20, hi + S // 5, lo - 10 * S]
    return out


def _generic(
    tf: TfBuffer, target: str, source: str, other: str, stamp: int, timeout: int
) -> tuple[object, ...]:
    try:
        a = tf.lookup(target, source, stamp, timeout)
        b = tf.lookup(target, other, stamp, timeout)
    except TransformError as exc:
        return ("error", str(exc))
    return (_bits(a.planar(), b.planar()), a.upside_down)


def _fast(
    tf: TfBuffer, target: str, source: str, other: str, stamp: int, timeout: int
) -> tuple[object, ...]:
    generic = tf.lookup
    used: list[str] = []

    def counted(*args: object) -> Transform:
        used.append("lookup")
        return generic(*args)  # type: ignore[arg-type]

    tf.lookup = counted  # type: ignore[method-assign]
    try:
        a, b, flipped = tf.planar_pair(target, source, other, stamp, timeout)
    except TransformError as exc:
        return ("error", str(exc))
    finally:
        del tf.lookup
    assert not used, "answered by the generic look-up, not the compiled one"
    assert all(type(v) is float for v in (*a, *b)) and type(flipped) is bool
    return (_bits(a, b), flipped)


PAIRS = [
    ("odom", "laser", "base"),
    ("map", "laser", "base"),
    ("world", "laser", "base"),
    ("world", "flipped", "mast"),
    ("odom", "flipped", "flipped"),
    ("odom", "wheel", "laser"),
    ("laser", "odom", "map"),  # upwards: the target's side of the chain
    ("wheel", "laser", "world"),
    ("mast", "laser", "base"),
    ("laser", "laser", "laser"),
]


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("timeout", [0, S // 10])
def test_planar_pair_is_the_generic_lookup_bit_for_bit(seed: int, timeout: int) -> None:
    tf, samples = _tree(seed)
    rng = np.random.default_rng(100 + seed)
    stamps = _stamps(samples, rng)
    errors = flips = 0
    for target, source, other in PAIRS:
        for st in stamps:
            want = _generic(tf, target, source, other, st, timeout)
            got = _fast(tf, target, source, other, st, timeout)
            assert got == want, (target, source, other, st, timeout)
            errors += want[0] == "error"
            flips += want[-1] is True
    assert errors > 0 and flips > 0  # both seen


def test_planar_pair_errors_are_the_lookups() -> None:
    tf, samples = _tree(3)
    tf.add("elsewhere", "island", 0, Transform(), static=True)
    for target, source, other in [
        ("odom", "lazer", "base"),
        ("odom", "laser", "bsae"),
        ("odom", "island", "base"),
        ("odom", "laser", "island"),
    ]:
        with pytest.raises(TransformError) as want:
            tf.lookup(target, source, samples[3])
            tf.lookup(target, other, samples[3])
        with pytest.raises(TransformError) as got:
            tf.planar_pair(target, source, other, samples[3])
        assert str(got.value) == str(want.value)


def test_planar_pair_sees_samples_added_later() -> None:
    tf, samples = _tree(4)
    st = samples[-1] + S
    assert _fast(tf, "odom", "laser", "base", st, 0)[0] == "error"
    tf.add("odom", "base", st, Transform((7.0, 8.0, 0.0)), static=False)
    assert _fast(tf, "odom", "laser", "base", st, 0) == _generic(tf, "odom", "laser", "base", st, 0)
    assert tf.planar_pair("odom", "base", "base", st)[0] == (7.0, 8.0, 0.0)


def test_planar_pair_with_static_numbers_of_other_types() -> None:
    """A static transform given as float32 (lookup computes partly in float32 then) is left to
    lookup; ints and float64 are Python's doubles either way."""
    for kind in (np.float32, np.float64, int):
        tf, samples = _tree(5)
        t = Transform(
            tuple(map(kind, (1.1, 0.3, 0.2))),  # type: ignore[arg-type]
            tuple(map(kind, (0.1, 0.2, 0.3, 0.927))) if kind is not int else (0, 0, 1, 0),  # type: ignore[arg-type]
        )
        tf.add("base", "odd", 0, t, static=True)
        for st in samples[:50]:
            want = _generic(tf, "odom", "odd", "base", st, 0)
            got = tf.planar_pair("odom", "odd", "base", st)
            assert (_bits(got[0], got[1]), got[2]) == want


def _reference(bag_path: Path, opts: RemapOptions, flip: bool = False) -> None:
    """placed_scans against the look-ups and usable_rays of every scan, bit for bit."""
    b = open_bag(bag_path)
    tf = load_transforms(b, pose_topic=opts.pose_topic, base_frame=opts.base_frame)
    if flip:
        tf.add(
            "base_footprint", "base_scan", 0, Transform((0.1, 0.0, 0.2), (1, 0, 0, 0)), static=True
        )
    pl = place(b, tf, opts)
    scans = [m.value for m in b.messages([pl.scan_topic])]
    placed = [s for s in placed_scans(b, tf, pl) if isinstance(s, PlacedScan)]
    assert len(placed) == len(scans) > 10
    for scan, s in zip(scans, placed, strict=True):
        laser = tf.lookup(pl.fixed_frame, pl.laser_frame, s.stamp_ns, pl.timeout_ns)
        base = tf.lookup(pl.fixed_frame, pl.base_frame, s.stamp_ns, pl.timeout_ns)
        assert laser.upside_down == flip
        assert _bits(s.laser, s.base) == _bits(laser.planar(), base.planar())
        r, a, counts = usable_rays(scan, laser.upside_down)
        assert s.rays == counts
        assert r.tobytes() == s.ranges.tobytes() and a.tobytes() == s.angles.tobytes()


@pytest.mark.parametrize(
    "opts",
    [RemapOptions(), RemapOptions(pose_topic="/odom"), RemapOptions(transform_timeout_s=0.0)],
    ids=["tf", "pose_topic", "no_timeout"],
)
def test_placed_scans_are_the_lookups(opts: RemapOptions) -> None:
    _reference(bag("short_jazzy", duration_s=6.0), opts)


def test_placed_scans_of_an_upside_down_laser() -> None:
    _reference(bag("short_jazzy", duration_s=6.0), RemapOptions(), flip=True)


def test_placed_scans_through_two_dynamic_links() -> None:
    path = bag("map_frame", duration_s=9.0, map_every_s=4.0, map_frame="map",
               map_offset=(2.5, -1.5, 0.7))  # fmt: skip
    _reference(path, RemapOptions())


_FMA = re.compile(r"\bv?f(?:n)?m(?:add|sub)(?:\d{3})?[sp][sd]\b")

_ASM = r"""
import json
import numba
from youbot_logs.bag import tf as m
buf = m.TfBuffer("asm")
buf.add("odom", "base", 0, m.Transform((1.0, 0.0, 0.0)), static=False)
buf.add("odom", "base", 10, m.Transform((2.0, 0.0, 0.0), (0.0, 0.0, 0.6, 0.8)), static=False)
buf.add("base", "laser", 0, m.Transform((0.1, 0.0, 0.0)), static=True)
buf.planar_pair("odom", "laser", "base", 5)

@numba.njit(fastmath=True)
def contracted(a, b, c):
    return a * b + c
contracted(1.0, 2.0, 3.0)
print(json.dumps({
    "control": contracted.inspect_asm(contracted.signatures[0]),
    "kernel": [m._planar_pair.inspect_asm(s) for s in m._planar_pair.signatures],
}))
"""


def test_the_compiled_placement_has_no_fused_multiply_add(tmp_path: Path) -> None:
    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip("the machine-code check reads x86-64 assembly")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")  # compiled here, not loaded
    proc = subprocess.run(
        [sys.executable, "-c", _ASM], capture_output=True, text=True, timeout=600, env=env, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    asm = json.loads(proc.stdout.strip().splitlines()[-1])
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    if " fma" in flags:
        assert _FMA.search(asm["control"]), "the FMA detector misses a fused multiply-add"
    assert len(asm["kernel"]) == 1
    text = asm["kernel"][0]
    assert "mulsd" in text or "mulpd" in text
    hit = _FMA.search(text)
    assert hit is None, hit.group(0) if hit else ""
