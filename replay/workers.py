"""Where a campaign's runs execute: a pool of local worker processes, or Ray (a local runtime or
a cluster), with the same outcome either way.

:func:`run_tasks` runs ``fn(*args[i])`` for every ``i`` and hands each :class:`TaskResult` back
as it lands. A run lost with its worker process or its Ray node starts again, up to ``retries``
times, with one line each (``emit``); one lost every time is reported failed in one line, and
the campaign's files let the same command finish it later. Ray's own output goes to a log file
in the campaign's folder (or stays on the terminal with ``--debug``), and an address where no
cluster answers is one line.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import socket
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from youbot_logs.errors import InputError, OutputError

RAY_LOG = "ray.log"
"""Where Ray's own output goes, in the campaign's folder (``--debug``: the terminal)."""


@dataclass(frozen=True)
class TaskResult:
    """What one run reports back: its row (None when it failed), or its one-line error."""

    index: int
    name: str
    row: dict[str, Any] | None
    error: str | None = None
    skipped: bool = False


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
            with output_to(ray_log):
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
def output_to(path: Path | None) -> Iterator[None]:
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


__all__ = [
    "CONNECT_TIMEOUT_S",
    "NO_WORKERS_GRACE_S",
    "RAY_LOG",
    "RETRIES",
    "Outcome",
    "TaskResult",
    "output_to",
    "probe_address",
    "ray_available",
    "run_tasks",
    "submission_order",
]
