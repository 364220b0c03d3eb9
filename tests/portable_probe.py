"""Run in a subprocess by tests/test_portable.py under one CPU variant (environment variables).

    python tests/portable_probe.py OUT.mcap REFERENCE.mcap

Prints one JSON line: what this process's maths libraries do (a fingerprint of libm's sin,
exp, atan2 on fixed arguments, numpy's active SIMD dispatch targets, numba's target CPU), then
records the golden session into OUT.mcap with the CLI (``record -o OUT --duration 10 --seed
0``) and replays REFERENCE.mcap with its logged configuration (``replay REFERENCE --json``).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import struct
import sys


def libm_fingerprint() -> str:
    h = hashlib.sha256()
    for i in range(20000):
        x = (i - 10000) * 0.0012345678901
        h.update(struct.pack("<3d", math.sin(x), math.exp(x * 0.05), math.atan2(x, 1.7)))
    return h.hexdigest()[:16]


def main() -> None:
    out, reference = sys.argv[1], sys.argv[2]
    import numba
    import numpy._core._multiarray_umath as npcore

    from youbot_logs.cli import main as cli

    numpy_dispatch = [f for f in npcore.__cpu_dispatch__ if npcore.__cpu_features__.get(f)]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc_record = cli(["record", "-o", out, "--duration", "10", "--seed", "0", "--quiet"])
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc_replay = cli(["replay", reference, "--json"])
    lines = [ln for ln in buf.getvalue().splitlines() if ln.strip()]
    print(
        json.dumps(
            {
                "libm": libm_fingerprint(),
                "numpy_dispatch": numpy_dispatch,
                "numba_cpu": numba.config.CPU_NAME or "host",
                "record_rc": rc_record,
                "replay_rc": rc_replay,
                "replay": json.loads(lines[-1]) if lines else None,
            }
        )
    )


if __name__ == "__main__":
    main()
