"""Read ahead on a second core: the items of an iterator, produced by a background thread.

A replay spends most of its time in two kinds of work: decoding the log (zstd, CDR: Python
code holding the GIL, zstd releasing it) and the compiled mapping kernel (``nogil``). With the
decoding in a thread of its own, the kernel of one scan runs while the next messages decode.
Items travel in batches, so the hand-over costs a few microseconds per batch, not per message.
"""

from __future__ import annotations

import contextlib
import queue
import threading
from collections.abc import Generator, Iterator
from typing import Generic, TypeVar

T = TypeVar("T")

_END = object()


class _Failure:
    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


class _Worker(Generic[T]):
    def __init__(self, items: Iterator[T], batch: int, depth: int) -> None:
        self.items = items
        self.batch = batch
        self.queue: queue.Queue[object] = queue.Queue(maxsize=depth)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="youbot-logs-prefetch", daemon=True)

    def _put(self, item: object) -> bool:
        while not self.stop.is_set():
            try:
                self.queue.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def _run(self) -> None:
        try:
            buf: list[T] = []
            size = 1  # the first items go out at once, then full batches
            for item in self.items:
                buf.append(item)
                if len(buf) >= size:
                    if not self._put(buf):
                        return
                    buf = []
                    size = self.batch
            if buf and not self._put(buf):
                return
            self._put(_END)
        except BaseException as exc:  # handed to the consumer, raised there
            self._put(_Failure(exc))
        finally:
            close = getattr(self.items, "close", None)
            if close is not None:
                close()


def prefetched(items: Iterator[T], *, batch: int = 64, depth: int = 8) -> Generator[T, None, None]:
    """The items of ``items`` in their order, produced ahead by a background thread (at most
    ``depth`` batches of ``batch`` items waiting). An exception of ``items`` is raised here at
    its place in the sequence. Closing this generator early (``break``, an exception,
    Ctrl-C in the consumer) stops the thread and closes ``items`` before it returns."""
    worker = _Worker(items, max(int(batch), 1), max(int(depth), 1))
    worker.thread.start()
    try:
        while True:
            got = worker.queue.get()
            if got is _END:
                return
            if isinstance(got, _Failure):
                raise got.exc
            assert isinstance(got, list)
            yield from got
    finally:
        worker.stop.set()
        while worker.thread.is_alive():
            with contextlib.suppress(queue.Empty):
                worker.queue.get(timeout=0.05)
        worker.thread.join()


__all__ = ["prefetched"]
