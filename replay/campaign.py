"""Campaigns: record or replay many sessions as one job, on Ray (or local worker processes).

* :class:`RecordCampaign`: the product of scenes, strategies, seeds and a configuration grid;
  each session is recorded into ``DIR/<name>.mcap`` exactly as ``youbot-logs record`` would
  alone, and ``DIR/sessions.parquet`` gets one row per session (its parameters and the figures
  of :mod:`youbot_logs.compare`).
* :class:`ReplayCampaign`: every log × every grid point, each run exactly as ``youbot-logs
  replay`` would alone; ``DIR/replays.parquet`` gets one row per run (the ``--json`` summary
  plus the grid values) and ``DIR/instants/log=<log>/config=<config>/part-0.parquet`` the
  per-instant map comparisons, a partitioned dataset (``pandas.read_parquet("DIR/instants")``).

Every run writes its own result files under ``DIR`` before it reports done (a finished log, a
``runs/*.json`` row), so a campaign that is interrupted, or that lost a worker, is resumed by
running the same command again: finished runs are skipped. The tables are rebuilt from the run
files in the campaign's own order, so they are identical to sequential runs, whatever the
order the workers finished in.

The runs go to Ray when it is installed (``pip install 'youbot-logs[ray]'``): a local runtime
started and stopped by the command, or an existing cluster (``address``); without Ray, or with
``backend="local"``, to a pool of local worker processes.
"""

from __future__ import annotations

import contextlib
import gc
import itertools
import json
import math
import os
import re
import socket
import sys
import time
import tomllib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from youbot_logs.errors import ConfigError, InputError, OutputError

SESSIONS_TABLE = "sessions.parquet"
REPLAYS_TABLE = "replays.parquet"
INSTANTS_DIR = "instants"
RUNS_DIR = "runs"
RAY_LOG = "ray.log"
"""Where Ray's own output goes (``DIR/ray.log``) while a campaign runs on Ray, unless shown."""
PARTIAL = "partial"
"""The mark of a file still being written (``.<name>.<pid>.partial...``); :func:`sweep_partials`
removes those a lost worker left behind."""

Grid = tuple[tuple[str, tuple[str, ...]], ...]
"""``((key, (value, ...)), ...)``: a configuration grid, in the order given."""


def parse_grid(items: Iterable[str]) -> Grid:
    """``["mapping.p_free=0.3,0.35", ...]`` → ``(("mapping.p_free", ("0.3", "0.35")), ...)``."""
    out: list[tuple[str, tuple[str, ...]]] = []
    for item in items:
        key, sep, values = item.partition("=")
        vals = tuple(v.strip() for v in values.split(",") if v.strip())
        if not sep or not key.strip() or not vals:
            raise InputError(
                f"--grid {item!r}: expected KEY=V1,V2,... (e.g. mapping.p_free=0.3,0.35)"
            )
        if any(k == key.strip() for k, _ in out):
            raise InputError(f"--grid: {key.strip()} is given twice")
        out.append((key.strip(), vals))
    return tuple(out)


def grid_points(grid: Grid) -> list[tuple[tuple[str, str], ...]]:
    """Every combination of the grid's values (the first key varies slowest); one empty point
    for an empty grid."""
    keys = [k for k, _ in grid]
    return [
        tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in grid))
    ]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-") or "x"


def point_name(point: Sequence[tuple[str, str]]) -> str:
    """A grid point as a file-name part: ``p_free-0.3+nodes-80`` (``logged`` when empty)."""
    if not point:
        return "logged"
    return "+".join(f"{_slug(k.rsplit('.', 1)[-1])}-{_slug(v)}" for k, v in point)


def check_grid_keys(grid: Grid) -> None:
    """Every grid key and value is one the configuration accepts (checked before any work)."""
    from youbot_logs.config import Config

    for point in grid_points(grid):
        Config().with_overrides([f"{k}={v}" for k, v in point])


@dataclass(frozen=True)
class SessionSpec:
    """One session of a record campaign."""

    scene: str
    strategy: str
    seed: int
    duration: float
    point: tuple[tuple[str, str], ...] = ()

    @property
    def name(self) -> str:
        """``<scene>_<strategy>_s<seed>[_<point>]`` (file-name safe)."""
        base = f"{_slug(self.scene.replace(':', '-'))}_{self.strategy}_s{self.seed}"
        return base if not self.point else f"{base}_{point_name(self.point)}"

    def argv(self, out: Path) -> list[str]:
        """The ``youbot-logs`` arguments that record this session into ``out``."""
        args = ["record", "-o", str(out), "--scene", self.scene, "--strategy", self.strategy]
        args += ["--seed", str(self.seed), "--duration", repr(self.duration), "--quiet", "--json"]
        for k, v in self.point:
            args += ["--set", f"{k}={v}"]
        return args


@dataclass(frozen=True)
class RecordCampaign:
    """The product scenes × strategies × seeds × grid points, in that order."""

    scenes: tuple[str, ...]
    strategies: tuple[str, ...] = ("seed",)
    seeds: tuple[int, ...] = (0,)
    duration: float = 300.0
    grid: Grid = ()

    def __post_init__(self) -> None:
        if not self.scenes or not self.strategies or not self.seeds:
            raise InputError("a record campaign needs at least one scene, strategy and seed")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(
                f"campaign duration must be a positive number of seconds, got {self.duration}"
            )
        if any(s < 0 for s in self.seeds):
            raise InputError("campaign seeds must be non-negative")

    def sessions(self) -> list[SessionSpec]:
        """Every session, in the campaign's order."""
        return [
            SessionSpec(scene, strategy, seed, self.duration, point)
            for scene, strategy, seed, point in itertools.product(
                self.scenes, self.strategies, self.seeds, grid_points(self.grid)
            )
        ]


def load_spec(path: str | os.PathLike[str]) -> RecordCampaign:
    """A record campaign from TOML::

    scenes = ["house", "random:1"]
    strategies = ["seed", "frontier"]
    seeds = [0, 1]
    duration = 300
    [grid]
    "mapping.p_free" = [0.3, 0.35]
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from None
    known = {"scenes", "strategies", "seeds", "duration", "grid"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(
            f"{p}: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}"
        )

    def strings(key: str, default: Sequence[str]) -> tuple[str, ...]:
        v = data.get(key, list(default))
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise ConfigError(f"{p}: {key} must be a list of strings")
        return tuple(v)

    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not all(
        isinstance(s, int) and not isinstance(s, bool) for s in seeds
    ):
        raise ConfigError(f"{p}: seeds must be a list of whole numbers")
    duration = data.get("duration", 300.0)
    if isinstance(duration, bool) or not isinstance(duration, int | float):
        raise ConfigError(f"{p}: duration must be a number of seconds")
    grid_table = data.get("grid", {})
    if not isinstance(grid_table, dict):
        raise ConfigError(f"{p}: [grid] must be a table of key = [values]")
    grid: list[tuple[str, tuple[str, ...]]] = []
    for key, values in grid_table.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{p}: grid {key} must be a non-empty list of values")
        grid.append((str(key), tuple(_toml_value(v) for v in values)))
    return RecordCampaign(
        scenes=strings("scenes", ["house"]),
        strategies=strings("strategies", ["seed"]),
        seeds=tuple(seeds),
        duration=float(duration),
        grid=tuple(grid),
    )


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


@dataclass(frozen=True)
class ReplayRun:
    """One run of a replay campaign: a log and a grid point."""

    log: str
    point: tuple[tuple[str, str], ...]

    @property
    def log_name(self) -> str:
        return Path(self.log).stem

    @property
    def config_name(self) -> str:
        return point_name(self.point)

    @property
    def overrides(self) -> list[str]:
        return [f"{k}={v}" for k, v in self.point]


@dataclass(frozen=True)
class ReplayCampaign:
    """Every log × every grid point (the log varies slowest)."""

    logs: tuple[str, ...]
    grid: Grid = ()

    def __post_init__(self) -> None:
        if not self.logs:
            raise InputError("a replay campaign needs at least one log")
        stems = [Path(p).stem for p in self.logs]
        dup = sorted({s for s in stems if stems.count(s) > 1})
        if dup:
            raise InputError(
                f"logs with the same name {', '.join(dup)}: rename them (the name keys the results)"
            )

    def runs(self) -> list[ReplayRun]:
        return [ReplayRun(log, point) for log in self.logs for point in grid_points(self.grid)]


# -- the tasks (run in a worker: Ray or a local process) ---------------------------------------


@dataclass(frozen=True)
class TaskResult:
    """What one run reports back: its row (None when it failed), or its one-line error."""

    index: int
    name: str
    row: dict[str, Any] | None
    error: str | None = None
    skipped: bool = False


class _Worker:
    """What a worker process does once, after its first run."""

    settled = False

    @classmethod
    def settle(cls) -> None:
        """At the end of the first run (every import done, the kernels loaded): what is alive
        then, out of the cyclic garbage collector's sight (``gc.freeze``, as the console
        script does after its imports). Modules, numba's state and the kernels live as long as
        the process; unfrozen, every full collection of a later run's garbage walks them again
        (0.1 s each after a replay)."""
        if not cls.settled:
            cls.settled = True
            gc.collect()
            gc.freeze()


def record_task(index: int, spec: SessionSpec, out_dir: str) -> TaskResult:
    """Record ``spec`` into ``out_dir/<name>.mcap`` (skipped when it is already there), then
    compute its :mod:`~youbot_logs.compare` figures."""
    from youbot_logs.compare import session_figures
    from youbot_logs.errors import YoubotLogsError
    from youbot_logs.recorder import record_session, resolve_config

    out = Path(out_dir) / f"{spec.name}.mcap"
    skipped = out.exists()
    if not skipped:
        # Recorded beside its final name and moved into place when complete: a campaign killed
        # mid-session leaves no log that a resume would take for finished.
        tmp = out.with_name(f".{spec.name}.{os.getpid()}.{PARTIAL}.mcap")
        try:
            cfg = resolve_config(
                strategy=spec.strategy, overrides=[f"{k}={v}" for k, v in spec.point]
            )
            record_session(tmp, cfg, scene=spec.scene, seed=spec.seed, duration=spec.duration)
        except YoubotLogsError as exc:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            return TaskResult(index, spec.name, None, str(exc).replace(str(tmp), str(out)))
        os.replace(tmp, out)
    figures = session_figures(out)
    changes = "; ".join(f"{k}={v}" for k, v in spec.point)
    row: dict[str, Any] = figures.row(spec.name, changes)
    row.update({k: v for k, v in spec.point})
    row["path"] = str(out)
    _Worker.settle()
    return TaskResult(index, spec.name, row, skipped=skipped)


def replay_task(index: int, run: ReplayRun, out_dir: str, background: bool = False) -> TaskResult:
    """Replay ``run.log`` with ``run.point``'s overrides as ``replay --json`` would; write the
    summary row to ``runs/<log>/<config>.json`` and the per-instant table to the dataset.
    A campaign's parallelism is its workers, one core each: the task maps on its own thread
    unless ``background`` (a second thread, as a single ``replay`` does)."""
    name = f"{run.log_name}/{run.config_name}"
    row_file = Path(out_dir) / RUNS_DIR / run.log_name / f"{run.config_name}.json"
    if row_file.exists():
        return TaskResult(index, name, json.loads(row_file.read_text()), skipped=True)
    from youbot_logs.errors import YoubotLogsError
    from youbot_logs.replay.run import replay_file

    try:
        result = replay_file(run.log, run.overrides, background=background)
    except YoubotLogsError as exc:
        return TaskResult(index, name, None, str(exc))
    from youbot_logs.outputs import write_fault

    part = Path(out_dir) / INSTANTS_DIR / f"log={run.log_name}" / f"config={run.config_name}"
    maps = result.maps.copy()
    for k, v in run.point:
        maps[k] = v
    try:
        part.mkdir(parents=True, exist_ok=True)
        _write_beside(
            part / "part-0.parquet",
            lambda tmp: maps.to_parquet(tmp, index=False),
            part / f".part-0.parquet.{os.getpid()}.{PARTIAL}",
        )
        row = _row_of(run, result)
        row_file.parent.mkdir(parents=True, exist_ok=True)
        # In the row's own order (not sorted): a resumed campaign reads it back as this run
        # made it, so its table has the columns of a campaign that ran in one go.
        text = json.dumps(row, allow_nan=True)
        _write_beside(
            row_file,
            lambda tmp: tmp.write_text(text),
            row_file.with_name(f".{row_file.name}.{os.getpid()}.{PARTIAL}"),
        )
    except OSError as exc:  # mkdir on a full or read-only disk
        return TaskResult(index, name, None, str(write_fault(row_file, exc)))
    except YoubotLogsError as exc:  # a write fault: the run is not done, a resume redoes it
        return TaskResult(index, name, None, str(exc))
    _Worker.settle()
    return TaskResult(index, name, row)


def _row_of(run: ReplayRun, result: Any) -> dict[str, Any]:
    """The summary row of a replay run (``runs/<log>/<config>.json``)."""
    summary = result.summary.as_dict()
    summary.setdefault("log", run.log)
    row: dict[str, Any] = {"log": run.log_name, "config": run.config_name, **dict(run.point)}
    row["path"] = str(summary.get("log", run.log))
    row.update({k: v for k, v in summary.items() if k not in row and _flat(v)})
    row["changes"] = json.dumps(summary.get("changes", {}), sort_keys=True)
    return row


def _flat(v: object) -> bool:
    return v is None or isinstance(v, bool | int | float | str)


# -- running many tasks -------------------------------------------------------------------------


RETRIES = 2
"""How many times a run lost with its worker or its node is started again (by default)."""

CONNECT_TIMEOUT_S = 5.0
"""How long ``address``'s port may take to answer before the cluster is called unreachable."""

NO_WORKERS_GRACE_S = 30.0
"""How long a cluster may have no CPU left (every worker node lost) before the runs still
waiting for one are reported failed."""

_BOUNDED_CONNECT = {
    # ray.init(address=...) retries a cluster that does not answer 20 times, ~40 s each (13
    # minutes, printing warnings). One attempt, with short waits: about 15 s.
    "RAY_gcs_server_port_wait_time_s": "1",
    "RAY_gcs_rpc_server_connect_timeout_s": "3",
    "RAY_py_gcs_connect_timeout_s": "8",
}


@dataclass
class Outcome:
    """How a campaign went: the results in campaign order (None where a run did not finish),
    the runs started again after their worker or node was lost, and the nodes lost."""

    results: list[TaskResult | None]
    interrupted: bool = False
    backend: str = "local"
    errors: list[TaskResult] = field(default_factory=list)
    retried: list[str] = field(default_factory=list)
    lost_nodes: list[str] = field(default_factory=list)

    @property
    def finished(self) -> list[TaskResult]:
        return [r for r in self.results if r is not None and r.row is not None]


def ray_available() -> bool:
    """Whether Ray can be imported here."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def run_tasks(
    fn: Callable[..., TaskResult],
    args: Sequence[tuple[Any, ...]],
    *,
    jobs: int,
    backend: str = "auto",
    address: str | None = None,
    on_result: Callable[[TaskResult], None] | None = None,
    costs: Sequence[float] | None = None,
    retries: int = RETRIES,
    on_event: Callable[[str], None] | None = None,
    ray_log: Path | None = None,
) -> Outcome:
    """Run ``fn(*a)`` for every ``a`` of ``args``; ``on_result`` is called as each finishes.

    ``backend``: ``ray``, ``local`` (worker processes) or ``auto`` (Ray if installed). A
    :class:`KeyboardInterrupt` cancels the runs not yet finished and returns what finished
    (``interrupted``); each run's own files are complete or absent.

    ``costs``: an estimate of each run's length (any unit, e.g. its log's size). Workers take
    the runs longest first (ties in the given order), so the last runs to start are the
    short ones and the workers finish close together; the results stay in the given order.

    A run lost with its worker process or its Ray node is started again, up to ``retries``
    times, on the workers that remain; after that it is reported failed (and the same campaign
    run again starts it afresh). ``on_event`` gets one line for each lost node and each run
    started again. ``ray_log``: while Ray runs, everything this process writes to its stdout
    and stderr (Ray's notices, its core's log lines, forwarded worker output) is appended to
    that file instead of reaching the terminal; ``None`` leaves it where it goes.
    """
    if jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}")
    if retries < 0:
        raise InputError(f"--retries must be 0 or more, got {retries}")
    if costs is not None and len(costs) != len(args):
        raise InputError(f"{len(costs)} costs for {len(args)} runs")
    order = submission_order(len(args), costs)
    use_ray = backend == "ray" or (backend == "auto" and (address is not None or ray_available()))
    if backend not in ("auto", "ray", "local"):
        raise InputError(f"unknown backend {backend!r} (auto, ray, local)")
    if address is not None and not use_ray:
        raise InputError("--address needs the Ray backend")
    events = _Events(on_event)
    if use_ray:
        # Ray reads its C++ settings from the environment once, when it is first imported: set
        # before, they hold for the campaign (this process only; it starts no Ray processes
        # when it joins a cluster).
        env = {} if address is None else _BOUNDED_CONNECT
        with _environment({k: v for k, v in env.items() if k not in os.environ}):
            if not ray_available():
                raise InputError(
                    "Ray is not installed: pip install 'youbot-logs[ray]' (or --backend local)"
                )
            with _output_to(ray_log):
                return _run_ray(
                    fn,
                    args,
                    order,
                    jobs=jobs,
                    address=address,
                    on_result=on_result,
                    retries=retries,
                    events=events,
                    ray_log=ray_log,
                )
    return _run_local(
        fn, args, order, jobs=jobs, on_result=on_result, retries=retries, events=events
    )


def submission_order(n: int, costs: Sequence[float] | None) -> list[int]:
    """The order to hand ``n`` runs to the workers: longest first by ``costs`` (ties, and no
    costs at all, in the given order)."""
    if costs is None:
        return list(range(n))
    return sorted(range(n), key=lambda k: -costs[k])


class _Events:
    """The one-line notices of a campaign (a lost node, a run started again)."""

    def __init__(self, sink: Callable[[str], None] | None) -> None:
        self.sink = sink

    def __call__(self, text: str) -> None:
        if self.sink is not None:
            self.sink(text)


def _run_name(index: int, args: Sequence[tuple[Any, ...]]) -> str:
    """The name a run's results go by (``house_seed_s0``, ``h0/p_free-0.3``) from its task
    arguments ``(index, spec_or_run, ...)``."""
    a = args[index]
    target: Any = a[1] if len(a) > 1 else index
    name = getattr(target, "name", None)
    if isinstance(name, str):
        return name
    if hasattr(target, "log_name"):
        return f"{target.log_name}/{target.config_name}"
    return f"run {index}"


def _crashed(index: int, args: Sequence[tuple[Any, ...]], exc: BaseException) -> TaskResult:
    """A run that raised instead of reporting (a bug in it): one line, the rest go on."""
    text = str(exc).strip().splitlines()
    return TaskResult(
        index,
        _run_name(index, args),
        None,
        f"crashed: {type(exc).__name__}: {text[-1] if text else ''}",
    )


def _given_up(index: int, args: Sequence[tuple[Any, ...]], why: str, attempts: int) -> TaskResult:
    """A run lost every time it was started: one line; the same command again retries it."""
    times = "once" if attempts == 1 else f"{attempts} times"
    return TaskResult(
        index,
        _run_name(index, args),
        None,
        f"lost {times} ({why}); run the same command again to finish it",
    )


def _finish(out: Outcome, res: TaskResult, on_result: Callable[[TaskResult], None] | None) -> None:
    out.results[res.index] = res
    if res.row is None:
        out.errors.append(res)
    if on_result is not None:
        on_result(res)


def _attempt(n: int, retries: int) -> str:
    return f"attempt {n} of {retries + 1}"


def _run_local(
    fn: Callable[..., TaskResult],
    args: Sequence[tuple[Any, ...]],
    order: Sequence[int],
    *,
    jobs: int,
    on_result: Callable[[TaskResult], None] | None,
    retries: int = RETRIES,
    events: _Events | None = None,
) -> Outcome:
    from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    note = events if events is not None else _Events(None)
    out = Outcome([None] * len(args), backend="local")
    if jobs == 1:
        try:
            for k in order:
                try:
                    res = fn(*args[k])
                except Exception as exc:  # a bug in one run must not stop the others
                    res = _crashed(k, args, exc)
                _finish(out, res, on_result)
        except KeyboardInterrupt:
            out.interrupted = True
        return out
    attempts = dict.fromkeys(order, 1)
    queue = list(order)
    while queue and not out.interrupted:
        # One pool; when one of its processes dies (killed, out of memory) the pool breaks and
        # every run not finished fails with BrokenProcessPool: those go to a new pool.
        pool = ProcessPoolExecutor(max_workers=jobs)
        index: dict[Future[TaskResult], int] = {pool.submit(fn, *args[k]): k for k in queue}
        pending: set[Future[TaskResult]] = set(index)
        started: set[int] = set()  # runs seen handed to a worker (the ones a death can take)
        broken: list[int] = []
        try:
            while pending:
                started |= {index[f] for f in pending if f.running()}
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                for f in done:
                    try:
                        res = f.result()
                    except BrokenProcessPool:
                        broken.append(index[f])
                        continue
                    except Exception as exc:  # a bug in one run
                        res = _crashed(index[f], args, exc)
                    _finish(out, res, on_result)
        except KeyboardInterrupt:
            out.interrupted = True
            for f in pending:
                f.cancel()
        finally:
            pool.shutdown(wait=not out.interrupted and not broken, cancel_futures=True)
        queue = []
        if broken and not out.interrupted:
            broken.sort(key=list(order).index)
            lost = [k for k in broken if k in started] or broken
            for k in lost:
                attempts[k] += 1
            given_up = [k for k in lost if attempts[k] > retries + 1]
            queue = [k for k in broken if k not in given_up]
            again = [k for k in lost if k not in given_up]
            out.retried += [_run_name(k, args) for k in again]
            names = ", ".join(_run_name(k, args) for k in lost)
            note(
                f"a local worker process died (running {names}): "
                f"{len(queue)} unfinished run(s) start again on new workers"
            )
            for k in given_up:
                _finish(out, _given_up(k, args, "its worker process died", retries + 1), on_result)
    return out


_LOST_ERRORS = (
    "WorkerCrashedError",
    "NodeDiedError",
    "LocalRayletDiedError",
    "ObjectLostError",
    "OutOfMemoryError",
)
"""Ray's errors for a run lost with its worker process or node (not a failure of the run's own
code): started again."""


def _lost_reason(exc: BaseException) -> str | None:
    """Why a run was lost with its worker or node (one phrase), or None when ``exc`` is not
    such a loss."""
    kinds = {c.__name__ for c in type(exc).__mro__}
    if not kinds & set(_LOST_ERRORS):
        return None
    if "NodeDiedError" in kinds:
        m = re.search(r"node ID: ([0-9a-f]{8})", str(exc))
        return f"its Ray node {m.group(1)} died" if m else "its Ray node died"
    if "OutOfMemoryError" in kinds:
        return "its Ray worker was killed for lack of memory"
    if "LocalRayletDiedError" in kinds:
        return "the Ray node of this process died"
    if "ObjectLostError" in kinds:
        return "its result was lost with its Ray node"
    return "its Ray worker process died"


class _NodeWatch:
    """The cluster's nodes, looked at every ``every`` seconds: the ones lost since, and whether
    any CPU is left to run on."""

    def __init__(self, ray: Any, every: float = 2.0) -> None:
        self.ray = ray
        self.every = every
        self.alive: dict[str, str] = {}
        self.reported: set[str] = set()
        self.last = -math.inf
        self.no_cpu_since: float | None = None
        self.poll()

    def poll(self) -> list[str]:
        """The nodes lost since the last look, as ``<id> (<address>)``."""
        now = time.monotonic()
        if now - self.last < self.every:
            return []
        self.last = now
        try:
            nodes = self.ray.nodes()
        except Exception:  # the cluster's head not answering: the runs' errors say it
            return []
        lost: list[str] = []
        cpus = 0.0
        for n in nodes:
            node_id = str(n.get("NodeID", ""))
            where = str(n.get("NodeManagerAddress", "?"))
            if n.get("Alive"):
                self.alive[node_id] = where
                cpus += float(n.get("Resources", {}).get("CPU", 0.0))
            elif node_id in self.alive and node_id not in self.reported:
                self.reported.add(node_id)
                lost.append(f"{node_id[:8]} ({where})")
        if cpus >= 1.0:
            self.no_cpu_since = None
        elif self.no_cpu_since is None:
            self.no_cpu_since = now
        return lost

    def died(self, exc: BaseException) -> str | None:
        """The node a :class:`ray.exceptions.NodeDiedError` names, as ``<id> (<address>)``,
        when it was not reported lost before (then it will not be again)."""
        m = re.search(r"node ID: ([0-9a-f]+)", str(exc))
        if m is None or m.group(1) in self.reported:
            return None
        self.reported.add(m.group(1))
        ip = re.search(r"Node IP: ([0-9A-Fa-f.:]+[0-9A-Fa-f])", str(exc))
        where = self.alive.get(m.group(1), ip.group(1) if ip else "?")
        return f"{m.group(1)[:8]} ({where})"

    def starved_for(self) -> float:
        """Seconds since the cluster last had a CPU to run on (0 while it has)."""
        return 0.0 if self.no_cpu_since is None else time.monotonic() - self.no_cpu_since


def _run_ray(
    fn: Callable[..., TaskResult],
    args: Sequence[tuple[Any, ...]],
    order: Sequence[int],
    *,
    jobs: int,
    address: str | None,
    on_result: Callable[[TaskResult], None] | None,
    retries: int = RETRIES,
    events: _Events | None = None,
    ray_log: Path | None = None,
) -> Outcome:
    import ray

    note = events if events is not None else _Events(None)
    out = Outcome([None] * len(args), backend="ray" if address is None else f"ray at {address}")
    started_here = not ray.is_initialized()
    if started_here:
        _ray_init(ray, jobs=jobs, address=address)
    see_log = f" (Ray's own log: {ray_log})" if ray_log is not None else ""
    # No retries by Ray itself: a lost run comes back here as an error, is said in one line,
    # and is started again by this loop.
    remote = ray.remote(num_cpus=1, max_retries=0)(fn)
    index = {remote.remote(*args[k]): k for k in order}
    attempts = dict.fromkeys(order, 1)
    pending = list(index)
    try:
        watch = _NodeWatch(ray)
        while pending:
            done, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            for node in watch.poll():
                out.lost_nodes.append(node)
                note(f"lost Ray node {node}: its runs start again on the other nodes{see_log}")
            for ref in done:
                k = index.pop(ref)
                try:
                    res = ray.get(ref)
                except Exception as exc:  # a bug in the run, or a lost worker or node
                    why = _lost_reason(exc)
                    dead = watch.died(exc)
                    if dead is not None:  # said by the run's own line
                        out.lost_nodes.append(dead)
                    if why is None:
                        res = _crashed(k, args, exc)
                    elif attempts[k] <= retries:
                        attempts[k] += 1
                        again = remote.remote(*args[k])
                        index[again] = k
                        pending.append(again)
                        out.retried.append(_run_name(k, args))
                        note(
                            f"{_run_name(k, args)}: {why}; started again "
                            f"({_attempt(attempts[k], retries)})"
                        )
                        continue
                    else:
                        res = _given_up(k, args, why, attempts[k])
                _finish(out, res, on_result)
            if pending and watch.starved_for() > NO_WORKERS_GRACE_S:
                for ref in pending:
                    with contextlib.suppress(Exception):
                        ray.cancel(ref, force=False)
                    k = index[ref]
                    res = _given_up(k, args, "no Ray node with a CPU is left", attempts[k])
                    _finish(out, res, on_result)
                pending = []
    except KeyboardInterrupt:
        out.interrupted = True
        if not started_here:
            # On a cluster we do not own: withdraw what has not run. (A runtime we started is
            # shut down below, which ends its workers; force-cancelling a task that is just
            # finishing can crash the driver in Ray 2.61: "Tried to complete task that was
            # not pending".) Each run's files are complete or absent either way.
            for ref in pending:
                with contextlib.suppress(ray.exceptions.RayError, ValueError):
                    ray.cancel(ref, force=False)
    finally:
        if started_here and _shutdown_ray(ray):
            out.interrupted = True
    return out


def _ray_init(ray: Any, *, jobs: int, address: str | None) -> None:
    """Start a local Ray runtime of ``jobs`` CPUs, or join the cluster at ``address``: one
    :class:`InputError` line when it cannot be reached (at once when nothing listens there;
    within about 20 s when something does that is not Ray, with :data:`_BOUNDED_CONNECT` in
    the environment, not Ray's 13 minutes of retries)."""
    kwargs: dict[str, Any] = {
        "include_dashboard": False,
        # Worker output comes to this process (and so to the campaign's Ray log, or to the
        # terminal with --debug), as Ray's own notices do.
        "log_to_driver": True,
        "configure_logging": False,
    }
    if address is None:
        kwargs["num_cpus"] = jobs
    else:
        probe_address(address)
        kwargs["address"] = address
    where = f" at {address}" if address else ""
    try:
        ray.init(**kwargs)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InputError(f"cannot start or reach Ray{where}: {first}") from None


def probe_address(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """An :class:`InputError` unless something answers at ``address``'s host and port (``HOST:PORT``
    or ``ray://HOST:PORT``; ``auto`` and ``local`` are left to Ray)."""
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        if address in ("auto", "local"):
            return
        raise InputError(f"--address {address!r}: expected HOST:PORT (e.g. 127.0.0.1:6379) or auto")
    host = host.strip("[]") or "127.0.0.1"
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except TimeoutError:
        raise InputError(
            f"no Ray cluster at {address}: no answer within {timeout:g} s "
            "(start one with `ray start --head`, or leave out --address for a local runtime)"
        ) from None
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise InputError(
            f"no Ray cluster at {address}: {reason.lower()} "
            "(start one with `ray start --head`, or leave out --address for a local runtime)"
        ) from None


@contextlib.contextmanager
def _environment(env: dict[str, str]) -> Iterator[None]:
    """``env`` set in this process's environment for the block, as it was after."""
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def _output_to(path: Path | None) -> Iterator[None]:
    """Everything written to this process's stdout and stderr during the block (file
    descriptors 1 and 2: Ray's C++ core, the threads by which Ray prints its notices and
    forwarded worker output) appended to ``path``; ``None``: left alone. Whoever must still
    reach the terminal meanwhile writes to a duplicate of the descriptor taken before."""
    if path is None:
        yield
        return
    try:
        log = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write Ray's log ({exc.strerror or exc})") from None
    _flush_std()
    saved = (os.dup(1), os.dup(2))
    try:
        os.dup2(log, 1)
        os.dup2(log, 2)
        yield
    finally:
        _flush_std()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, log):
            os.close(fd)


def _flush_std() -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()


def _shutdown_ray(ray: Any) -> bool:
    """``ray.shutdown()``, finished even when a Ctrl-C lands in it (Ray 2.x can hold a SIGINT
    while ``ray.wait`` blocks and raise it only here; escaping, it lost every finished result):
    whether one did."""
    try:
        ray.shutdown()
    except KeyboardInterrupt:
        ray.shutdown()
        return True
    return False


def sweep_partials(out_dir: Path) -> int:
    """Remove the files a run lost mid-write left in ``out_dir`` (a worker killed while it wrote
    ``.<name>.<pid>.partial...``): how many. Call it only when no run of the campaign is
    still running."""
    patterns = (
        f".*.{PARTIAL}.mcap",
        f"{RUNS_DIR}/*/.*.{PARTIAL}",
        f"{INSTANTS_DIR}/*/*/.*.{PARTIAL}",
    )
    n = 0
    for pattern in patterns:
        for p in out_dir.glob(pattern):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                n += 1
    return n


# -- the tables -------------------------------------------------------------------------------


def sessions_table(results: Sequence[TaskResult | None]) -> Any:
    """``sessions.parquet``: the finished sessions' rows in campaign order."""
    import pandas as pd

    rows = [r.row for r in results if r is not None and r.row is not None]
    return pd.DataFrame(rows)


def replays_table(results: Sequence[TaskResult | None]) -> Any:
    """``replays.parquet``: the finished runs' rows in campaign order."""
    import pandas as pd

    rows = [r.row for r in results if r is not None and r.row is not None]
    return pd.DataFrame(rows)


def write_table(df: Any, path: Path) -> None:
    """Write a table beside its name, then move it into place (a write fault: one line naming
    ``path``, and nothing left of it)."""
    _write_beside(path, lambda tmp: df.to_parquet(tmp, index=False))


def _write_beside(path: Path, write: Callable[[Path], object], partial: Path | None = None) -> None:
    """``write(partial)``, then move it to ``path``; on an OS error (disk full, ...) the partial
    file is removed and the error is an :class:`~youbot_logs.errors.OutputError` naming
    ``path``."""
    from youbot_logs.outputs import write_fault

    tmp = partial if partial is not None else path.with_name(path.name + ".partial")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise write_fault(path, exc) from None


__all__ = [
    "INSTANTS_DIR",
    "RAY_LOG",
    "REPLAYS_TABLE",
    "RETRIES",
    "RUNS_DIR",
    "SESSIONS_TABLE",
    "Grid",
    "Outcome",
    "RecordCampaign",
    "ReplayCampaign",
    "ReplayRun",
    "SessionSpec",
    "TaskResult",
    "check_grid_keys",
    "grid_points",
    "load_spec",
    "parse_grid",
    "point_name",
    "probe_address",
    "ray_available",
    "record_task",
    "replay_task",
    "replays_table",
    "run_tasks",
    "sessions_table",
    "submission_order",
    "sweep_partials",
    "write_table",
]
