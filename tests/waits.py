"""Waiting on events in tests, never on a guessed sleep or a spinning loop.

Loopback UDP: Linux hands a datagram sent to 127.0.0.1 to the receiving socket's queue
inside ``sendto`` and keeps one sender's datagrams in order, so once a receiver is
readable every datagram sent before is queued. ``wait_readable`` blocks in ``select``
on the receiver (no polling); ``collect`` gathers the results of a non-blocking
``poll`` until there are enough, blocking on readability between calls.
"""

from __future__ import annotations

import select
import time
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def wait_readable(obj: Any, timeout: float = 5.0) -> bool:
    """Block until ``obj`` (anything with fileno()) is readable; False on timeout."""
    ready, _, _ = select.select([obj], [], [], timeout)
    return bool(ready)


def collect(poll: Callable[[], list[T]], count: int, obj: Any, timeout: float = 5.0) -> list[T]:
    """``poll()`` results until ``count`` items came, waiting on ``obj`` in between (at most
    ``timeout`` s in all: a test that gets fewer fails on its own assertion)."""
    got: list[T] = []
    end = time.monotonic() + timeout
    while True:
        got += poll()
        left = end - time.monotonic()
        if len(got) >= count or left <= 0 or not wait_readable(obj, left):
            return got
