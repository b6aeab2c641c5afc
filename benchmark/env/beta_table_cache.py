"""A batch's store of Beta disturbance tables, so that an episode started again takes its
table instead of drawing it (:class:`BetaTableCache`)."""

from __future__ import annotations

from collections.abc import Callable, Hashable

import numpy as np


class BetaTableCache:
    """The Beta disturbance tables a batch has drawn, by what they were drawn from, so that
    an episode started again takes its table instead of drawing it anew. In a cell the
    evaluation's episodes are reset at every checkpoint with seeds that depend on neither
    the agent nor the checkpoint, so from the second checkpoint on each promised
    episode's table is found here.

    Valid because a table is a function of its key alone
    (:meth:`BetaDisturbance.reset <benchmark.env.variations.BetaDisturbance.reset>`: the
    law, the table generator's seed, ``(a, b)`` and the rows drawn; the scale and shape
    are those of the batch's copies, one variation's), and the table generator is the
    table's own: nothing else draws from it, so a hit leaves every other draw as it was.

    Only the tables of promised episodes are kept (:meth:`BetaDisturbance.prepare_reset
    <benchmark.env.variations.BetaDisturbance.prepare_reset>`: an episode of a known
    length), read-only, as long as they take at most ``max_bytes``; later tables are
    drawn and not kept.

    Attributes:
        hits, misses: tables taken from the cache, and drawn by :meth:`table`.
        bytes: the memory the kept tables' numbers take (each adds a few hundred bytes
            more: its key, the array object).
    """

    def __init__(self, max_bytes: int = 32 * 2**20) -> None:
        self.max_bytes = max_bytes
        self._tables: dict[Hashable, np.ndarray] = {}
        self.hits = self.misses = self.bytes = 0

    def table(self, key: Hashable, draw: Callable[[], np.ndarray]) -> np.ndarray:
        """The table of ``key``: from the cache (read-only), or ``draw()`` (kept if there
        is room)."""
        found = self._tables.get(key)
        if found is not None:
            self.hits += 1
            return found
        self.misses += 1
        table = draw()
        if self.bytes + table.nbytes <= self.max_bytes:
            table.flags.writeable = False
            self._tables[key] = table
            self.bytes += table.nbytes
        return table
