"""youbot_logs.log.prefetch: read-ahead in a thread keeps order, errors and early exits."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest

from youbot_logs.log.prefetch import prefetched


def test_items_in_order() -> None:
    assert list(prefetched(iter(range(1000)), batch=7, depth=2)) == list(range(1000))
    assert list(prefetched(iter([]))) == []


def test_an_error_is_raised_at_its_place() -> None:
    def items() -> Iterator[int]:
        yield from range(10)
        raise ValueError("broken at 10")

    seen: list[int] = []
    with pytest.raises(ValueError, match="broken at 10"):
        for v in prefetched(items(), batch=3):
            seen.append(v)
    assert seen == list(range(10))


def test_stopping_early_closes_the_source() -> None:
    closed = threading.Event()

    def items() -> Iterator[int]:
        try:
            i = 0
            while True:
                yield i
                i += 1
        finally:
            closed.set()

    before = threading.active_count()
    gen = prefetched(items(), batch=4, depth=2)
    for v in gen:
        if v == 20:
            break
    gen.close()
    assert closed.is_set()
    assert threading.active_count() == before
