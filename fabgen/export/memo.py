"""A memo bounded by the size of what it keeps, for the exporters' per-process caches.

:func:`functools.lru_cache` bounds by count, and a count fits neither use here:
a mesh's text is 10 kB for a flexure and 300 kB for a link, and a 50-module
finger's 156 meshes came round in turn through a 128-entry cache, so every
call missed (256 formats where 156 do, measured).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

V = TypeVar("V")


class SizedMemo(Generic[V]):
    """Values by key, at most ``limit`` units of ``size`` in all, the oldest dropped first.

    A value over a quarter of ``limit`` is computed and returned but not kept; ``None`` is
    never kept (a miss is recomputed, as a failure should be).
    """

    def __init__(self, limit: int, size: Callable[[Hashable, V], int]) -> None:
        self.limit, self._size = limit, size
        self.entries: dict[Hashable, V] = {}
        self.held = 0

    def get(self, key: Hashable, compute: Callable[[], V | None]) -> V | None:
        value = self.entries.get(key)
        if value is not None:
            return value
        value = compute()
        cost = 0 if value is None else self._size(key, value)
        if value is not None and cost <= self.limit // 4:
            while self.entries and self.held + cost > self.limit:
                oldest = next(iter(self.entries))
                self.held -= self._size(oldest, self.entries.pop(oldest))
            self.entries[key] = value
            self.held += cost
        return value
