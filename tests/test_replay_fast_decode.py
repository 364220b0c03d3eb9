"""The replay's short paths give what the general ones give: rows are the raw messages, scans and
poses read off their bytes are the decoded records' values (and bad bytes raise the decoder's
error), the logged grids are :func:`logged_grid`'s, and the re-planning's navigation mask, kept
from plan to plan, is ``stack.navigation_free`` of the map at every plan."""

from __future__ import annotations

import struct
from dataclasses import astuple
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from youbot_logs import stack
from youbot_logs.errors import LogError
from youbot_logs.log import cdr
from youbot_logs.log import messages as msg
from youbot_logs.log.reader import LogReader, RawMessage
from youbot_logs.replay.run import _LoggedGrids, logged_grid, open_inputs, replay_file

REFERENCE = Path(__file__).parent / "data" / "house_seed0_10s.mcap"


def test_rows_are_the_raw_messages() -> None:
    with LogReader(REFERENCE) as r:
        for topics in (None, ["/pose", "/scan", "/map/state", "/events"], ["/scan"]):
            rows = list(r.iter_rows(topics))
            raws = [astuple(x) for x in r.iter_raw(topics)]
            assert rows == raws and rows
            assert all(
                RawMessage(*row) == RawMessage(*raw) for row, raw in zip(rows, raws, strict=True)
            )


def test_scan_and_pose_values_are_the_decoded_ones() -> None:
    with LogReader(REFERENCE) as r:
        n = 0
        for row in r.iter_rows(["/scan", "/pose"]):
            rec = r.decode(RawMessage(*row))
            if isinstance(rec, msg.LaserScan):
                amin, inc, rmax, ranges = r.scan_values(row)
                assert (amin, inc, rmax) == (rec.angle_min, rec.angle_increment, rec.range_max)
                assert ranges.dtype == np.float32
                assert ranges.tobytes() == rec.ranges.tobytes()
            else:
                assert isinstance(rec, msg.PoseStamped)
                got = r.pose_values(row)
                assert [struct.pack("<d", v) for v in got] == [
                    struct.pack("<d", v) for v in rec.pose.xy_yaw()
                ]
            n += 1
        assert n > 100


def _first(r: LogReader, topic: str) -> tuple[str, int, int, int, str, str, bytes]:
    return next(iter(r.iter_rows([topic])))


@pytest.mark.parametrize("cut", [3, 10, 20, 70, -1])
def test_cut_scan_bytes_raise_the_decoder_error(cut: int) -> None:
    with LogReader(REFERENCE) as r:
        row = _first(r, "/scan")
        bad = (*row[:6], row[6][:cut])
        with pytest.raises(LogError) as slow:
            r.decode(RawMessage(*bad))
        with pytest.raises(LogError) as fast:
            r.scan_values(bad)
        assert str(fast.value) == str(slow.value)


@pytest.mark.parametrize("cut", [3, 10, 20, 40, -1])
def test_cut_pose_bytes_raise_the_decoder_error(cut: int) -> None:
    with LogReader(REFERENCE) as r:
        row = _first(r, "/pose")
        bad = (*row[:6], row[6][:cut])
        with pytest.raises(LogError) as slow:
            r.decode(RawMessage(*bad))
        with pytest.raises(LogError) as fast:
            r.pose_values(bad)
        assert str(fast.value) == str(slow.value)


def test_bad_frame_name_is_refused_by_both() -> None:
    with LogReader(REFERENCE) as r:
        for topic, fn in (("/scan", r.scan_values), ("/pose", r.pose_values)):
            row = _first(r, topic)
            data = bytearray(row[6])
            data[16] = 0xFF  # first byte of the frame name: not UTF-8
            bad = (*row[:6], bytes(data))
            with pytest.raises(cdr.CdrError):
                cdr.decode(row[4], bad[6])
            with pytest.raises(LogError) as fast:
                fn(bad)
            with pytest.raises(LogError) as slow:
                r.decode(RawMessage(*bad))
            assert str(fast.value) == str(slow.value)


def _bits(a: Any) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


def test_pose_array_is_pose_values_row_by_row() -> None:
    with LogReader(REFERENCE) as r:
        for topic in ("/pose", "/ground_truth/pose"):
            rows = list(r.iter_rows([topic]))
            assert len(rows) > 100
            one = np.asarray([r.pose_values(row) for row in rows], dtype=np.float64)
            fast = cdr.pose_stamped_columns([row[6] for row in rows])
            assert fast is not None  # one layout: the one-pass path is the one measured
            assert _bits(r.pose_array(rows)) == _bits(one)
        assert r.pose_array([]).shape == (0, 3)


def test_pose_columns_of_made_up_quaternions_are_bit_exact() -> None:
    """Quaternions of every quadrant, signed zeros and the axes: the column read and the yaw
    of :func:`quaternion_to_yaw_array` match the scalar read bit for bit."""
    rng = np.random.default_rng(7)
    with LogReader(REFERENCE) as r:
        row = _first(r, "/pose")
        o = 16 + struct.unpack_from("<I", row[6], 12)[0]
        o += -(o - 4) % 8
        quats = list(rng.normal(size=(200, 4)))
        quats += [
            np.array(q, dtype=np.float64)
            for q in (
                (0.0, 0.0, 0.0, 1.0),
                (0.0, 0.0, 1.0, 0.0),
                (0.0, 0.0, -0.0, -1.0),
                (0.0, 0.0, 0.7071067811865476, 0.7071067811865476),
                (-0.0, 0.0, 0.0, -0.0),
            )
        ]
        rows = []
        for q in quats:
            data = bytearray(row[6])
            struct.pack_into("<4d", data, o + 24, *q)
            rows.append((*row[:6], bytes(data)))
        one = np.asarray([r.pose_values(x) for x in rows], dtype=np.float64)
        assert _bits(r.pose_array(rows)) == _bits(one)


def test_pose_array_of_mixed_or_bad_rows_reads_them_one_by_one() -> None:
    with LogReader(REFERENCE) as r:
        rows = list(r.iter_rows(["/pose"]))[:20]
        longer = (*rows[3][:6], rows[3][6] + b"\x00" * 8)  # trailing bytes: read, not refused
        mixed = [*rows[:3], longer, *rows[4:]]
        assert cdr.pose_stamped_columns([x[6] for x in mixed]) is None
        one = np.asarray([r.pose_values(x) for x in mixed], dtype=np.float64)
        assert _bits(r.pose_array(mixed)) == _bits(one)
        data = bytearray(rows[5][6])
        data[16] = 0xFF  # a frame name that is not UTF-8 in one message of the list
        bad = [*rows[:5], (*rows[5][:6], bytes(data)), *rows[6:]]
        assert cdr.pose_stamped_columns([x[6] for x in bad]) is None
        with pytest.raises(LogError) as one_by_one:
            r.pose_values(bad[5])
        with pytest.raises(LogError) as many:
            r.pose_array(bad)
        assert str(many.value) == str(one_by_one.value)
        cut = [*rows[:2], (*rows[2][:6], rows[2][6][:30]), *rows[3:]]
        with pytest.raises(LogError):
            r.pose_array(cut)


def test_scan_geometry_is_checked_when_it_changes() -> None:
    with LogReader(REFERENCE) as r:
        row = _first(r, "/scan")
        r.scan_values(row)  # the geometry of the log: checked once, then known
        data = bytearray(row[6])
        # angle_increment (the third float after the 24-byte header of frame "laser") -> 0
        o = 16 + struct.unpack_from("<I", data, 12)[0]
        o += -(o - 4) % 4
        struct.pack_into("<f", data, o + 8, 0.0)
        with pytest.raises(LogError, match="angle_increment is 0"):
            r.scan_values((*row[:6], bytes(data)))


def test_logged_grids_are_logged_grid() -> None:
    with LogReader(REFERENCE) as r:
        inputs = open_inputs(r, REFERENCE, None, [])
        grids = _LoggedGrids(inputs.logged)
        n = 0
        for _, _, rec in r.iter_messages(["/map/state"]):
            assert isinstance(rec, msg.MapState)
            a, b = grids.get(rec), logged_grid(inputs.logged, rec)
            assert a.spec == b.spec and a.cfg == b.cfg and a.levels == b.levels
            assert a.scans_inserted == b.scans_inserted and a.last_box == b.last_box
            assert a.logodds.dtype == b.logodds.dtype and a.logodds.shape == b.logodds.shape
            assert np.array_equal(a.logodds, b.logodds)
            n += 1
        assert n > 3


@pytest.mark.parametrize("overrides", [[], ["robot.radius=0.45"], ["planner.unknown_is_free=true"]])
def test_navigation_mask_is_navigation_free_at_every_plan(
    monkeypatch: pytest.MonkeyPatch, overrides: list[str]
) -> None:
    seen: list[int] = []
    real = stack.plan

    def checked(grid: Any, cfg: Any, req: Any, free: Any = None) -> Any:
        assert free is not None
        assert np.array_equal(free, stack.navigation_free(grid, cfg))
        seen.append(req.counter)
        return real(grid, cfg, req, free)

    monkeypatch.setattr(stack, "plan", checked)
    res = replay_file(REFERENCE, overrides)
    assert len(seen) == len(res.plan_rows) > 1
