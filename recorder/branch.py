"""``branch``: a closed-loop what-if from any logged instant, exact.

A recording is deterministic and its log holds the configuration, the scene, the seed and, on
``/youbot_logs/checkpoint``, the loop's whole state at regular steps
(:mod:`youbot_logs.recorder.checkpoint`). :func:`branch_log` resumes the loop at the last
checkpoint at or before the branch point T (or at 0 when the log has none), steps it as it was
recorded up to T, then runs it with the changed configuration. The output is a complete session
log: the parent's messages before T copied, then the continuation. With no change every message
from T on is the parent's, byte for byte (the configuration and scene topics and the metadata
name the branch).
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from youbot_logs import config as configmod
from youbot_logs import rng as rngmod
from youbot_logs.config import Config
from youbot_logs.errors import ConfigError, LogError
from youbot_logs.log import messages as msg
from youbot_logs.log.logged import logged_config, logged_scene
from youbot_logs.log.reader import LogReader, RawMessage
from youbot_logs.log.topics import CHECKPOINT_TOPIC, CONFIG_TOPIC, SCENE_TOPIC
from youbot_logs.log.writer import LogWriter
from youbot_logs.recorder import checkpoint
from youbot_logs.recorder.session import (
    FIXED_KEYS,
    FORMAT_VERSION,
    Loop,
    NullSink,
    Progress,
    Session,
    SessionSummary,
    reconfigure,
    restore,
)
from youbot_logs.sim.scene import Scene

BRANCH_METADATA = "branch"
"""The metadata record naming a branch's parent, branch point and changes."""
KEPT_CHECKPOINTS = 4
"""Checkpoints at or before T tried (the last first; the others are the fallbacks when it is
damaged)."""
CHECKPOINT_WINDOW_NS = 60_000_000_000
"""Checkpoints are looked for in this much log time before T first (then in all of it)."""


@dataclass(frozen=True)
class BranchResult:
    """What a branch did."""

    path: str
    parent: str
    parent_sha256: str
    at: float
    """The branch point, s of sim time (a control step's)."""
    at_step: int
    changes: tuple[tuple[str, str, str], ...]
    """``(key, parent value, branch value)`` of every key the branch changed."""
    resumed_from: float | None
    """Sim time of the checkpoint the loop resumed from; None: re-simulated from 0."""
    notes: tuple[str, ...] = ()
    """One line each: fallbacks taken (no checkpoint, a damaged one)."""
    summary: SessionSummary = field(default_factory=SessionSummary)
    wall_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["changes"] = [list(c) for c in self.changes]
        out["notes"] = list(self.notes)
        return out


@dataclass(frozen=True)
class _Parent:
    path: Path
    meta: dict[str, str]
    cfg: Config
    scene: Scene
    seed: int
    duration: float
    until_coverage: float | None
    end_ns: int
    """Log time of the parent's last step (its ``session_end``)."""
    branch_at_ns: int
    """The parent's own branch point (0 for a recording)."""


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
    return h.hexdigest()


def _parent(reader: LogReader, path: Path) -> _Parent:
    meta = reader.metadata().get("youbot_logs")
    if meta is None or "seed" not in meta or "scene" not in meta:
        raise LogError(
            f"{path}: not a youbot-logs recording (a foreign bag has no simulator to resume)"
        )
    version = meta.get("format_version", "?")
    if version != FORMAT_VERSION:
        raise LogError(
            f"{path}: log format version {version}; this youbot-logs branches version "
            f"{FORMAT_VERSION} only"
        )
    cfg = logged_config(reader, path)
    text = reader.attachments().get("config.toml", b"").decode("utf-8", "replace")
    if "checkpoint_period_s" not in text:  # recorded before checkpoints existed
        cfg = cfg.with_values(
            {"log.checkpoint_period_s": 0.0, "log.checkpoint_plans": False}, source="old log"
        )
    scene_json = logged_scene(reader)
    if scene_json is None:
        raise LogError(f"{path}: has no scene (scene.json or {SCENE_TOPIC}) to resume")
    scene = Scene.from_json(scene_json, source=f"{path}:scene.json")
    end_ns = -1
    for topic, t_ns, rec in reader.last_messages("/events"):
        if topic == "/events" and isinstance(rec, msg.Log) and rec.name == "session_end":
            end_ns = t_ns
    if end_ns < 0:
        raise LogError(f"{path}: has no session_end event (cut short? run `youbot-logs recover`)")
    until = meta.get("until_coverage", "")
    bmeta = reader.metadata().get(BRANCH_METADATA, {})
    return _Parent(
        path=path,
        meta=dict(meta),
        cfg=cfg,
        scene=scene,
        seed=int(meta["seed"]),
        duration=float(meta.get("duration", "300.0")),
        until_coverage=float(until) if until else None,
        end_ns=end_ns,
        branch_at_ns=int(bmeta.get("at_ns", "0")),
    )


def resolve_at(reader: LogReader, parent: _Parent, at: str) -> int:
    """The control step of ``--at``: seconds, or ``event:KIND`` / ``event:KIND:N`` (the N-th
    event of that kind, from 1)."""
    dt_ns = round(parent.cfg.sim.dt * 1e9)
    path = parent.path
    end_s = parent.end_ns / 1e9
    text = at.strip()
    if text.startswith("event:"):
        parts = text.split(":")
        if len(parts) not in (2, 3) or not parts[1]:
            raise ConfigError(f"--at {at!r}: expected event:KIND or event:KIND:N")
        kind = parts[1]
        try:
            nth = int(parts[2]) if len(parts) == 3 else 1
        except ValueError:
            raise ConfigError(f"--at {at!r}: N must be a whole number from 1") from None
        if nth < 1:
            raise ConfigError(f"--at {at!r}: N must be a whole number from 1")
        seen = 0
        for _topic, t_ns, rec in reader.iter_messages(["/events"]):
            if isinstance(rec, msg.Log) and rec.name == kind:
                seen += 1
                if seen == nth:
                    if t_ns >= parent.end_ns:
                        break
                    return t_ns // dt_ns
        have = f"only {seen}" if seen else "no"
        raise LogError(
            f"{path}: --at {at}: the log has {have} {kind} event{'s' if seen != 1 else ''} "
            f"before its end at {end_s:g} s"
        )
    try:
        t = float(text)
    except ValueError:
        raise ConfigError(
            f"--at {at!r}: expected seconds of sim time, event:KIND or event:KIND:N"
        ) from None
    k = math.floor(t / parent.cfg.sim.dt + 1e-9) if math.isfinite(t) else -1
    if not math.isfinite(t) or t < 0 or k * dt_ns >= parent.end_ns:
        raise LogError(f"{path}: --at {at}: outside the log (0 to {end_s:g} s, end excluded)")
    return k


@dataclass(frozen=True)
class BranchPoint:
    """One instant a campaign branches a log at."""

    step: int
    """The control step."""
    at: float
    """Its sim time, s."""
    event: str = ""
    """``KIND:N`` when it is the N-th event of that kind (from 1); empty for a time."""
    end: float = 0.0
    """Sim time of the logged session's end, s."""
    spec: str = ""
    """The ``--at`` of :func:`branch_log` that names this instant alone (``event:KIND:N``,
    or the seconds given)."""


def branch_points(log: str | Path, at: str) -> tuple[BranchPoint, ...]:
    """Every instant ``at`` names in ``log``, in time order, for a campaign of branches.

    Seconds and ``event:KIND:N`` name one instant, as for :func:`branch_log`. ``event:KIND``
    names every event of that kind before the session's end (not only the first): each is a
    branch point, and events of one control step are one. A log where ``at`` names nothing
    (T outside it, fewer events) gives none; a log that cannot be branched at all (not a
    recording, another format version) is a :class:`LogError`."""
    src = Path(log)
    with LogReader(src) as reader:
        parent = _parent(reader, src)
        dt_ns = round(parent.cfg.sim.dt * 1e9)
        dt, end = parent.cfg.sim.dt, parent.end_ns / 1e9
        text = at.strip()
        parts = text.split(":")
        if text.startswith("event:") and len(parts) == 2 and parts[1]:
            out: list[BranchPoint] = []
            seen = 0
            for _topic, t_ns, rec in reader.iter_messages(["/events"]):
                if not (isinstance(rec, msg.Log) and rec.name == parts[1]):
                    continue
                seen += 1
                k = t_ns // dt_ns
                if t_ns >= parent.end_ns or k * dt_ns < parent.branch_at_ns:
                    continue
                if not out or out[-1].step != k:
                    label = f"{parts[1]}:{seen}"
                    out.append(BranchPoint(k, k * dt, label, end, f"event:{label}"))
            return tuple(out)
        try:
            k = resolve_at(reader, parent, text)
        except LogError:
            return ()
        if k * dt_ns < parent.branch_at_ns:
            return ()
        event = f"{parts[1]}:{parts[2]}" if text.startswith("event:") else ""
        return (BranchPoint(k, k * dt, event, end, text),)


def check_changes(old: Config, new: Config) -> tuple[tuple[str, str, str], ...]:
    """The keys ``new`` changes; ConfigError for one a branch cannot change."""
    out = []
    for key, a, b in old.diff(new):
        if key.startswith(FIXED_KEYS) and key != "sensor.noise":
            raise ConfigError(f"{key} cannot change at a branch point (the state depends on it)")
        out.append((key, str(a), str(b)))
    return tuple(out)


def branch_changes(log: str | Path, overrides: Sequence[str]) -> tuple[tuple[str, str, str], ...]:
    """What ``overrides`` change in ``log``'s configuration (see :func:`check_changes`): a
    :class:`ConfigError` for a key that cannot change at a branch point, a :class:`LogError`
    for a log that cannot be branched."""
    src = Path(log)
    with LogReader(src) as reader:
        cfg = _parent(reader, src).cfg
    return check_changes(cfg, cfg.with_overrides(list(overrides)))


def branch_log(
    log: str | Path,
    at: str,
    output: str | Path,
    *,
    overrides: Sequence[str] = (),
    config_file: str | None = None,
    duration: float | None = None,
    progress: Callable[[Progress], None] | None = None,
    stop_requested: Callable[[], bool] | None = None,
    note: Callable[[str], None] | None = None,
) -> BranchResult:
    """Branch ``log`` at ``at`` (seconds, or ``event:KIND[:N]``) into ``output`` with the
    configuration changed by ``config_file`` and ``overrides``, for ``duration`` s after the
    branch point (default: to the parent session's end). ``note`` gets the one-line notes of
    fallbacks as they happen. Nothing is left at ``output`` when it fails."""
    wall = time.perf_counter()
    src = Path(log)
    dst = Path(output)
    notes: list[str] = []

    def tell(line: str) -> None:
        notes.append(line)
        if note is not None:
            note(line)

    reader = LogReader(src)
    parent = _parent(reader, src)
    new_cfg = parent.cfg
    if config_file:
        new_cfg = configmod.load(config_file, base=new_cfg)
    new_cfg = new_cfg.with_overrides(list(overrides))
    changes = check_changes(parent.cfg, new_cfg)
    k_t = resolve_at(reader, parent, at)
    dt = parent.cfg.sim.dt
    dt_ns = round(dt * 1e9)
    t_ns = k_t * dt_ns
    if t_ns < parent.branch_at_ns:
        raise LogError(
            f"{src}: is itself a branch from {parent.branch_at_ns / 1e9:g} s; branch its parent "
            "for an instant before that"
        )
    if duration is not None and not (duration > 0 and math.isfinite(duration)):
        raise ConfigError(f"--duration {duration}: must be a positive number of seconds")
    total = parent.duration if duration is None else k_t * dt + duration
    session = Session(
        scene=parent.scene,
        cfg=parent.cfg,
        out_path=dst,
        seed=parent.seed,
        duration=total,
        until_coverage=parent.until_coverage,
        scene_spec=parent.meta.get("scene", ""),
        preset=parent.meta.get("preset", ""),
        progress=progress,
        stop_requested=stop_requested or (lambda: False),
        background_writer=False,
    )
    sha = file_sha256(src)
    branch_meta = {
        "parent": src.name,
        "parent_sha256": sha,
        "at": repr(k_t * dt),
        "at_ns": str(t_ns),
        "at_spec": at,
        "changes": " ".join(f"{k}={b}" for k, _a, b in changes),
        "parent_config": parent.cfg.to_toml(),
    }
    tmp = dst.with_name(dst.name + ".partial")
    writer = LogWriter.from_config(tmp, new_cfg.log)
    try:
        session.cfg = new_cfg
        session._write_header(
            writer,
            latched=False,
            extra={
                "branch_parent_sha256": sha,
                "branch_at": repr(k_t * dt),
                "branch_changes": branch_meta["changes"],
            },
        )
        writer.add_metadata(BRANCH_METADATA, branch_meta)
        session.cfg = parent.cfg
        kept, _whole = _copy_prefix(reader, writer, t_ns, parent.branch_at_ns, dt_ns)
        if changes:  # the latched configuration from T on (the one before T is copied)
            writer.write(CONFIG_TOPIC, t_ns, msg.String(new_cfg.to_toml()))
        loop, resumed = _resume(session, parent, kept, tell)
        try:
            if session.steps(loop, NullSink(), until=k_t):
                if loop.tally.reason == "interrupted":  # Ctrl-C before T: nothing to keep
                    raise KeyboardInterrupt
                raise LogError(f"{src}: the session ended before {k_t * dt:g} s when re-run")
            reconfigure(loop, new_cfg, parent.seed)
            session.cfg = new_cfg
            session.steps(loop, writer)
            summary = session.end(loop, writer)
        finally:
            loop.world.close()
        writer.close()
        os.replace(tmp, dst)
    except BaseException:
        with contextlib.suppress(Exception):
            writer.close()
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return BranchResult(
        path=str(dst),
        parent=str(src),
        parent_sha256=sha,
        at=k_t * dt,
        at_step=k_t,
        changes=changes,
        resumed_from=resumed,
        notes=tuple(notes),
        summary=session.finished(summary),
        wall_s=time.perf_counter() - wall,
    )


_Kept = deque[tuple[RawMessage, RawMessage | None]]


def _copy_prefix(
    reader: LogReader, writer: LogWriter, t_ns: int, since_ns: int, dt_ns: int
) -> tuple[_Kept, bool]:
    """Copy every message before ``t_ns``: the chunks that end before it as they are (when the
    log has a summary index), the rest message by message. Returns the last checkpoints at or
    before ``t_ns`` (from ``since_ns``), each with the ``/map/state`` logged before it, and
    whether chunks were copied whole."""
    defs = reader.channel_definitions()
    cut = 0
    raw_copied = False
    chunks = reader.chunk_indexes()
    known = reader.indexed_definitions()
    if chunks and known is not None:
        whole = []
        for ci in chunks:
            if ci.message_end_time >= t_ns:
                break
            whole.append(ci)
        nxt = chunks[len(whole)].chunk_start_offset if len(whole) < len(chunks) else 0
        if whole and nxt and writer.copy_chunks(reader.path, whole, nxt, *known):
            cut = nxt
            raw_copied = True
    for raw in reader.iter_raw(on_damage="raise", since_offset=cut):
        if raw.log_time_ns >= t_ns:
            break
        writer.write_raw(raw, *defs[raw.topic])
    return _checkpoints(reader, t_ns, since_ns, dt_ns), raw_copied


def _checkpoints(reader: LogReader, t_ns: int, since_ns: int, dt_ns: int) -> _Kept:
    """The last checkpoints at or before ``t_ns`` (and from ``since_ns``), each with the
    ``/map/state`` logged one step before it (the map it names)."""
    info = reader.summary.topics.get(CHECKPOINT_TOPIC)
    if info is None or not info.count:
        return deque()
    for window in (CHECKPOINT_WINDOW_NS, t_ns + 1):
        kept: _Kept = deque(maxlen=KEPT_CHECKPOINTS)
        maps: dict[int, RawMessage] = {}
        lo = max(since_ns, t_ns - window)
        topics = ["/map/state", CHECKPOINT_TOPIC]
        for raw in reader.iter_raw(topics, on_damage="skip", since_ns=max(0, lo - dt_ns)):
            if raw.log_time_ns > t_ns:
                break
            if raw.topic == "/map/state":
                maps[raw.log_time_ns] = raw
            elif raw.log_time_ns >= lo:
                kept.append((raw, maps.get(raw.log_time_ns - dt_ns)))
        if kept:
            return kept
    return deque()


def _world(session: Session, parent: _Parent) -> Any:
    from youbot_logs.sim.world import World  # the simulator only when branching

    return World(parent.scene, parent.cfg, noise_rng=rngmod.generator(parent.seed, "sensor_noise"))


def _resume(
    session: Session, parent: _Parent, kept: _Kept, tell: Callable[[str], None]
) -> tuple[Loop, float | None]:
    """The loop at the latest usable checkpoint of ``kept``, else at step 0."""
    from youbot_logs.log import cdr

    path = parent.path
    if not kept:
        tell(f"{path.name}: no checkpoint before the branch point; re-simulating from 0 s")
    for n, (raw, map_raw) in enumerate(reversed(kept)):
        at = raw.log_time_ns / 1e9
        world = _world(session, parent)
        try:
            rec = cdr.decode(raw.schema_name, raw.data)
            if not isinstance(rec, msg.SessionCheckpoint):
                raise checkpoint.CheckpointError("not a SessionCheckpoint")
            tree = checkpoint.peek(rec)
            if map_raw is None:
                raise checkpoint.CheckpointError("no /map/state before it")
            state = cdr.decode(map_raw.schema_name, map_raw.data)
            if not isinstance(state, msg.MapState):
                raise checkpoint.CheckpointError("its /map/state is not a MapState")
            loop = restore(session, world, tree, bytes(rec.data), state, map_raw.log_time_ns)
            if loop.k * round(parent.cfg.sim.dt * 1e9) != raw.log_time_ns:
                raise checkpoint.CheckpointError("its step is not its log time's")
            return loop, at
        except LogError as exc:
            world.close()
            left = len(kept) - n - 1
            then = (
                f"using the one before ({reversed_time(kept, n + 1)} s)"
                if left
                else "re-simulating from 0 s"
            )
            tell(f"{path.name}: the checkpoint at {at:g} s is damaged ({exc}); {then}")
    world = _world(session, parent)
    noise = world.noise_rng
    return session.begin(world, NullSink(), noise), None


def reversed_time(kept: _Kept, n: int) -> str:
    raw, _ = list(reversed(kept))[n]
    return f"{raw.log_time_ns / 1e9:g}"


__all__ = [
    "BRANCH_METADATA",
    "BranchPoint",
    "BranchResult",
    "branch_changes",
    "branch_log",
    "branch_points",
    "check_changes",
    "resolve_at",
]
