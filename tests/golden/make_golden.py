"""Re-record the reference session and rewrite its golden digests (a deliberate change only).

    python tests/golden/make_golden.py

Runs the command the golden file names (``youbot-logs record -o tests/data/house_seed0_10s.mcap
--duration 10 --seed 0``), then writes ``tests/golden/record_house_seed0_10s.json``: the whole
message digest, and per topic the message count and digest, so a failing golden test can say
which topics parted. Commit both files together, and say in the commit why the bytes changed.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
TESTS = HERE.parent
sys.path.insert(0, str(TESTS))

from conftest import message_digest, topic_digests  # noqa: E402

REFERENCE = TESTS / "data" / "house_seed0_10s.mcap"
GOLDEN = HERE / "record_house_seed0_10s.json"
ARGS = ["record", "--duration", "10", "--seed", "0"]


def main() -> None:
    REFERENCE.parent.mkdir(exist_ok=True)
    cmd = [sys.executable, "-m", "youbot_logs.cli", *ARGS, "-o", str(REFERENCE), "--force"]
    subprocess.run([*cmd, "--quiet"], check=True)
    golden = {
        "command": "youbot-logs " + " ".join([*ARGS[:1], "-o", "OUT.mcap", *ARGS[1:]]),
        "reference": REFERENCE.relative_to(TESTS.parent).as_posix(),
        "digest": message_digest(REFERENCE),
        "topics": topic_digests(REFERENCE),
    }
    GOLDEN.write_text(json.dumps(golden, indent=2) + "\n")
    print(f"{GOLDEN.name}: {golden['digest']}")


if __name__ == "__main__":
    main()
