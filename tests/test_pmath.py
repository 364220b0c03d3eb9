"""youbot_logs.pmath: portable maths, its three forms bit-identical, its accuracy as stated,
and no fused multiply-add in any compiled kernel."""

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
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

from youbot_logs import _pmath_nb as pnb
from youbot_logs import pmath
from youbot_logs.rng import generator, standard_normal

ROOT = Path(__file__).resolve().parents[1]
TWO_PI4 = 4.0 * math.pi
angles = st.floats(-TWO_PI4, TWO_PI4, allow_nan=False)
coords = st.floats(-1e3, 1e3, allow_nan=False)


@njit(cache=False)
def _nb_eval(x: np.ndarray, y: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    out = np.empty((7, x.size))
    for i in range(x.size):
        s, c = pnb.sincos(x[i])
        out[0, i] = s
        out[1, i] = c
        out[2, i] = pnb.atan2(y[i], x[i])
        out[3, i] = pnb.exp(x[i])
        out[4, i] = pnb.log(abs(y[i]))
        out[5, i] = pnb.hypot(x[i], y[i])
        out[6, i] = pnb.sin(x[i]) + pnb.cos(y[i])
    return out


def _bits(a: object) -> np.ndarray:  # type: ignore[type-arg]
    return np.asarray(a, dtype=np.float64).view(np.int64)


def _ulps(got: np.ndarray, ref: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    return np.abs(got - ref) / np.spacing(np.abs(ref))


SPECIAL = [0.0, -0.0, 1e-300, -1e-300, 5e-324, math.pi / 2, -math.pi, 1e5, 8e5, 700.0, -744.0]


def _args(n: int = 20000) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[type-arg]
    rng = np.random.default_rng(7)
    x = np.concatenate([SPECIAL, rng.uniform(-TWO_PI4, TWO_PI4, n)])
    y = np.concatenate(
        [
            [0.0, -0.0, 2.0, -3.0, 0.0, 1.0, -0.0, 4.0, -5.0, 1e-310, 6.0],
            rng.uniform(-50.0, 50.0, n),
        ]
    )
    return x, y


def test_scalar_numpy_and_numba_forms_are_bit_identical() -> None:
    x, y = _args()
    nb = _nb_eval(x, y)
    scalar = [
        [pmath.sin(v) for v in x],
        [pmath.cos(v) for v in x],
        [pmath.atan2(b, a) for a, b in zip(x, y, strict=True)],
        [pmath.exp(v) for v in x],
        [pmath.log(abs(v)) for v in y],
        [pmath.hypot(a, b) for a, b in zip(x, y, strict=True)],
        [pmath.sin(a) + pmath.cos(b) for a, b in zip(x, y, strict=True)],
    ]
    arrays = [
        pmath.sin_array(x),
        pmath.cos_array(x),
        pmath.atan2_array(y, x),
        pmath.exp_array(x),
        pmath.log_array(np.abs(y)),
        pmath.hypot_array(x, y),
        pmath.sin_array(x) + pmath.cos_array(y),
    ]
    for k, name in enumerate(["sin", "cos", "atan2", "exp", "log", "hypot", "sin+cos"]):
        assert np.array_equal(_bits(scalar[k]), _bits(nb[k])), f"{name}: scalar != numba"
        assert np.array_equal(_bits(scalar[k]), _bits(arrays[k])), f"{name}: scalar != numpy"


def test_accuracy_as_documented() -> None:
    rng = np.random.default_rng(11)
    x = rng.uniform(-TWO_PI4, TWO_PI4, 200_000)
    s, c = pmath.sincos_array(x)
    assert _ulps(s, np.array([math.sin(v) for v in x])).max() <= 1.0
    assert _ulps(c, np.array([math.cos(v) for v in x])).max() <= 1.0
    y = rng.uniform(-10.0, 10.0, x.size)
    a = pmath.atan2_array(y, x)
    assert _ulps(a, np.array([math.atan2(b, v) for v, b in zip(x, y, strict=True)])).max() <= 2.0
    e = rng.uniform(-700.0, 700.0, x.size)
    assert _ulps(pmath.exp_array(e), np.array([math.exp(v) for v in e])).max() <= 1.0
    p = np.exp(rng.uniform(-700.0, 700.0, x.size))
    assert _ulps(pmath.log_array(p), np.array([math.log(v) for v in p])).max() <= 1.0


@given(angles)
def test_sincos_property(x: float) -> None:
    s, c = pmath.sincos(x)
    for got, ref in ((s, math.sin(x)), (c, math.cos(x))):
        assert abs(got - ref) <= 1.0 * math.ulp(ref) or (ref == 0.0 and got == 0.0)
    sa, ca = pmath.sincos_array(np.array([x]))
    assert (_bits(sa)[0], _bits(ca)[0]) == (_bits(s)[()], _bits(c)[()])


@given(coords, coords)
def test_atan2_property(y: float, x: float) -> None:
    got, ref = pmath.atan2(y, x), math.atan2(y, x)
    assert abs(got - ref) <= 2.0 * math.ulp(ref)
    assert math.copysign(1.0, got) == math.copysign(1.0, ref)
    assert _bits(pmath.atan2_array(np.array([y]), np.array([x])))[0] == _bits(got)[()]


@given(st.floats(-745.0, 709.0, allow_nan=False))
def test_exp_property(x: float) -> None:
    got, ref = pmath.exp(x), math.exp(x)
    assert abs(got - ref) <= math.ulp(ref) or (ref < 1e-307 and abs(got - ref) <= 5e-324)


@given(st.floats(min_value=5e-324, max_value=1.7e308))
def test_log_property(x: float) -> None:
    got, ref = pmath.log(x), math.log(x)
    assert abs(got - ref) <= math.ulp(ref) or got == ref


def test_special_values() -> None:
    nan, inf = math.nan, math.inf
    assert math.isnan(pmath.sin(nan)) and math.isnan(pmath.cos(inf))
    assert math.isnan(pmath.sin(1e16))  # beyond the documented domain: NaN, never a guess
    assert pmath.atan2(0.0, -1.0) == math.pi and pmath.atan2(-0.0, 1.0) == 0.0
    assert math.copysign(1.0, pmath.atan2(-0.0, 1.0)) == -1.0
    assert pmath.atan2(-0.0, -0.0) == -math.pi
    assert pmath.atan2(inf, inf) == math.atan2(inf, inf)
    assert pmath.atan2(1.0, -inf) == math.pi
    assert pmath.exp(1000.0) == inf and pmath.exp(-1000.0) == 0.0 and pmath.exp(0.0) == 1.0
    assert pmath.log(1.0) == 0.0 and pmath.log(0.0) == -inf and math.isnan(pmath.log(-1.0))
    assert pmath.log(inf) == inf
    arr = np.array([nan, inf, -inf, 1e16])
    assert np.isnan(pmath.sin_array(arr)).all()
    assert np.array_equal(pmath.exp_array([1000.0, -1000.0]), [inf, 0.0])
    assert np.array_equal(pmath.log_array([0.0, inf]), [-inf, inf])
    assert np.isnan(pmath.log_array([-1.0, nan])).all()


def test_standard_normal_is_portable_and_normal() -> None:
    a = standard_normal(generator(3, "sensor_noise"), 100_001)
    b = standard_normal(generator(3, "sensor_noise"), 100_001)
    assert a.shape == (100_001,) and np.array_equal(a, b)
    assert abs(a.mean()) < 0.01 and abs(a.std() - 1.0) < 0.01
    assert abs(np.mean(a**4) - 3.0) < 0.05  # kurtosis of a normal
    # Consumes exactly 2 * ceil(n / 2) uniforms: the next draw is the same after 5 and after 6.
    g5, g6 = generator(1, "gps_noise"), generator(1, "gps_noise")
    standard_normal(g5, 5)
    standard_normal(g6, 6)
    assert g5.random() == g6.random()
    assert standard_normal(generator(0, "gps_noise"), 0).shape == (0,)


_FMA = re.compile(r"\bv?f(?:n)?m(?:add|sub)(?:\d{3})?[sp][sd]\b")

_ASM_SCRIPT = r"""
import json, re, sys
import numba
import numpy as np
from youbot_logs import stack
from youbot_logs.config import Config
from youbot_logs.control import guard
from youbot_logs.control import _kernels as control_kernels
from youbot_logs.explore import _kernels as explore_kernels
from youbot_logs.explore import frontier
from youbot_logs.mapping.kernels import compare, disk, fill, pair, rays, single, smooth
from youbot_logs.planning import _kernels
from youbot_logs.localization import _kernels as localization_kernels
sys.path.insert(0, sys.argv[1])
from conftest import record
import tempfile, pathlib
cfg = Config()
stack.warm_up(cfg)
with tempfile.TemporaryDirectory() as d:
    record(pathlib.Path(d) / "f.mcap", "--strategy", "frontier", duration=6.0)
    record(pathlib.Path(d) / "c.mcap", "--set", "mapping.update=per_cell", duration=2.0)
    record(pathlib.Path(d) / "b.mcap", "--preset", "best", duration=3.0)
    record(
        pathlib.Path(d) / "m.mcap",
        "--world",
        "realistic",
        "--set",
        "localization.kind=scan_match",
        "--set",
        "mapping.smooth_rays=5",
        "--set",
        "localization.structure_heading=true",
        duration=3.0,
    )
free = np.ones((20, 20), dtype=np.bool_)
_kernels.grid_astar(free, (1, 1), (15, 12))

@numba.njit(fastmath=True)
def contracted(a, b, c):
    return a * b + c
contracted(1.0, 2.0, 3.0)
out = {"control": contracted.inspect_asm(contracted.signatures[0])}
mods = (rays, single, pair, disk, fill, compare, smooth, _kernels, frontier, explore_kernels, guard)
for mod in (*mods, control_kernels, localization_kernels):
    for name, obj in vars(mod).items():
        if isinstance(obj, numba.core.registry.CPUDispatcher):
            out[mod.__name__ + "." + name] = [obj.inspect_asm(s) for s in obj.signatures]
print(json.dumps(out))
"""


def test_no_compiled_kernel_fuses_multiply_add(tmp_path: Path) -> None:
    """Every kernel compiled by a real session (seed and frontier strategies, both update
    modes, both planners, the best preset's A* and guard, the scan matcher, the structure
    heading, the scan smoothing) is free of FMA instructions; a fastmath function compiled
    beside them shows the check would see one."""
    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip("the machine-code check reads x86-64 assembly")
    # Fresh code (inspectable, not loaded from the cache), compiled for this very CPU: the host
    # target is where LLVM could use FMA instructions at all.
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")
    proc = subprocess.run(
        [sys.executable, "-c", _ASM_SCRIPT, str(ROOT / "tests")],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    asm = json.loads(proc.stdout.strip().splitlines()[-1])
    control = asm.pop("control")
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    if " fma" in flags:
        assert _FMA.search(control), "the FMA detector misses a fused multiply-add"
    compiled = {k: v for k, v in asm.items() if v}
    assert len(compiled) >= 12, sorted(asm)
    for name, listings in compiled.items():
        for text in listings:
            assert "mulsd" in text or "mulpd" in text or "cvtsi2sd" in text or "add" in text
            hit = _FMA.search(text)
            assert hit is None, f"{name} contains {hit.group(0) if hit else ''}"
