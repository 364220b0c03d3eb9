"""The example log in ``examples/``: what a first ``info`` / ``replay`` runs on before anything
is recorded. It must stay what a fresh recording with the same options gives, so it cannot rot."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import message_digest, record, run_json

from youbot_logs.cli import main

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "house_20s.mcap"
REMAKE = f"youbot-logs record -o {EXAMPLE.relative_to(EXAMPLE.parents[1])} --duration 20 --force"


def test_example_is_small_and_intact(capsys: pytest.CaptureFixture[str]) -> None:
    assert EXAMPLE.stat().st_size < 600 * 1024
    rc, d = run_json(["info", str(EXAMPLE), "--json"], capsys)
    assert rc == 0 and not d["damaged"]
    assert (d["scene"], d["strategy"], d["seed"]) == ("house", "seed", 0)


def test_example_replays_with_zero_difference(capsys: pytest.CaptureFixture[str]) -> None:
    rc, s = run_json(["replay", str(EXAMPLE), "--json"], capsys)
    assert rc == 0 and s["maps_compared"] > 0 and s["plans_compared"] > 0
    assert s["cells_changed_max"] == 0 and s["plans_changed"] == 0
    assert s["max_abs_dp_max"] == 0 and s["occupied_iou_final"] == 1.0
    rc = main(["replay", str(EXAMPLE), "--json", "--fail-on-diff"])
    assert rc == 0
    # the terminal shows shares in %, as compare does (--json keeps the fractions)
    from rich.console import Console

    from youbot_logs.cli.replay import render_summary

    console = Console(record=True, width=80)
    render_summary(s, console)
    text = console.export_text()
    row = next(ln for ln in text.splitlines() if "false-free rate" in ln)
    assert f"{100 * s['false_free_logged']:.2f} %" in row, text
    assert max(len(ln) for ln in text.splitlines()) <= 80


def test_example_is_a_fresh_recording(tmp_path: Path) -> None:
    fresh = record(tmp_path / "fresh.mcap", duration=20.0, seed=0)
    assert message_digest(EXAMPLE) == message_digest(fresh), (
        f"the example log is no longer what the recorder writes: re-make it with `{REMAKE}`"
    )


def test_record_takes_a_logged_scene_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`record --scene PATH.json`, as --help says: the scene a log holds records the same
    session as the name it was given by."""
    from youbot_logs.log.reader import LogReader

    with pytest.raises(SystemExit):
        main(["record", "--help"])
    assert "PATH.json" in capsys.readouterr().out
    with LogReader(EXAMPLE) as reader:
        scene = reader.attachments()["scene.json"]
    path = tmp_path / "house.json"
    path.write_bytes(scene)
    a = record(tmp_path / "a.mcap", "--scene", str(path), duration=2.0)
    b = record(tmp_path / "b.mcap", duration=2.0)
    assert _messages(a) == _messages(b)


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    """Every message but the latched configuration and scene (the scene spec differs)."""
    from youbot_logs.log.reader import LogReader

    with LogReader(path) as r:
        return [
            (m.topic, m.log_time_ns, bytes(m.data))
            for m in r.iter_raw()
            if m.topic not in ("/youbot_logs/scene", "/youbot_logs/config")
        ]


def test_seed_is_named_apart_from_the_seed_strategy(capsys: pytest.CaptureFixture[str]) -> None:
    """'seed' is both the TRS stack's strategy value and the random seed: the terminal says
    "random seed" for the number."""
    capsys.readouterr()
    assert main(["info", str(EXAMPLE)]) == 0
    out = " ".join(capsys.readouterr().out.split())  # the title may fold
    assert "strategy seed, random seed 0)" in out, out
    assert main(["compare", str(EXAMPLE)]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert any(r.split("│")[1].strip() == "random seed" for r in rows if r.count("│") > 2), rows
