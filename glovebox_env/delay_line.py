"""A fixed-length delay line for the master-to-slave command channel."""

from __future__ import annotations

from collections import deque
from typing import Generic, TypeVar

T = TypeVar("T")


class DelayLine(Generic[T]):
    """Returns what was pushed ``delay_ticks`` pushes ago (the oldest value until then)."""

    def __init__(self, *, delay_ticks: int, initial: T) -> None:
        if delay_ticks < 0:
            raise ValueError(f"delay_ticks must be >= 0, got {delay_ticks}")
        self.delay_ticks = delay_ticks
        self._buffer: deque[T] = deque([initial] * delay_ticks, maxlen=delay_ticks + 1)

    def reset(self, initial: T) -> None:
        """Fill the line with ``initial``."""
        self._buffer = deque([initial] * self.delay_ticks, maxlen=self.delay_ticks + 1)

    def push(self, value: T) -> T:
        """Insert ``value`` and return the value that leaves the line now."""
        if self.delay_ticks == 0:
            return value
        self._buffer.append(value)
        return self._buffer.popleft()
