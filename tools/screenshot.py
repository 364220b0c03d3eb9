"""Render a Rerun recording to PNG: Rerun's web viewer in headless Chromium (no display, no GPU).

    python tools/screenshot.py replay.rrd -o docs/replay_diff.png
    python tools/screenshot.py --url 'http://127.0.0.1:9090/?url=...' -o shot.png

With an ``.rrd`` the script serves it on 127.0.0.1 (``rerun --serve-web``, ports ``--port`` and
``--port`` + 1, never Rerun's default 9876 where another viewer may be listening), opens the
viewer in Chromium, waits until the picture stops changing (the recording has loaded and the time
cursor has reached its end) and writes the PNG. With ``--url`` it shoots a viewer that is
already served, e.g. by ``youbot-logs replay LOG --serve``.

Needs Debian's ``chromium`` (``apt-get install -y chromium``) and puppeteer-core
(``npm install --prefix tools``). Loading takes minutes on 2 cores: WebGL2 is SwiftShader's,
on the CPU. The browser runs under ``nice``; run one render at a time.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

TOOLS = Path(__file__).resolve().parent
ROOT = TOOLS.parent
sys.path.insert(0, str(ROOT))

from youbot_logs.replay.display.rerun_out import ViewerUnavailable, WebViewer  # noqa: E402

DEFAULT_PORT = 19090


def _check_tools() -> str:
    node = shutil.which("node")
    if node is None:
        sys.exit("screenshot: no `node` on PATH (Node.js 18 or later)")
    if not (TOOLS / "node_modules" / "puppeteer-core").is_dir():
        sys.exit("screenshot: puppeteer-core is missing: run `npm install --prefix tools`")
    browser = os.environ.get("CHROMIUM", "/usr/bin/chromium")
    if not Path(browser).exists():
        sys.exit(f"screenshot: no browser at {browser}: `apt-get install -y chromium`")
    return node


def shoot(url: str, out: Path, size: str, timeout_s: int, settle_s: int) -> int:
    """Run the Chromium script on ``url``; its exit code (0 settled, 2 timed out)."""
    node = _check_tools()
    cmd = [node, str(TOOLS / "screenshot.mjs"), url, str(out), size, str(timeout_s), str(settle_s)]
    nice = ["nice", "-n", "10"] if shutil.which("nice") else []
    return subprocess.run([*nice, *cmd], check=False).returncode


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("rrd", nargs="?", help="the .rrd to render")
    src.add_argument("--url", help="shoot a viewer already served at this URL")
    ap.add_argument("-o", "--output", required=True, help="PNG to write")
    ap.add_argument("--size", default="1600x1000", help="viewport WIDTHxHEIGHT (1600x1000)")
    ap.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"({DEFAULT_PORT}, and +1)")
    ap.add_argument("--timeout", type=int, default=900, help="seconds before giving up (900)")
    ap.add_argument("--settle", type=int, default=20, help="seconds unchanged = loaded (20)")
    args = ap.parse_args(argv)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    if args.url:
        code = shoot(args.url, out, args.size, args.timeout, args.settle)
    else:
        rrd = Path(args.rrd)
        if not rrd.is_file():
            sys.exit(f"screenshot: {rrd}: no such file")
        try:
            with WebViewer(args.port, files=[rrd.resolve()]) as viewer:
                print(f"serving {rrd} at {viewer.url}", file=sys.stderr)
                code = shoot(viewer.url, out, args.size, args.timeout, args.settle)
        except ViewerUnavailable as exc:
            sys.exit(f"screenshot: {exc}")
    if code in (0, 2) and out.is_file():
        print(f"wrote {out}" + (" (not settled: timed out)" if code == 2 else ""))
    return code


if __name__ == "__main__":
    sys.exit(main())
