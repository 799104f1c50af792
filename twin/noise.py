"""Seeded noise for the sensing and drive models, drawn in blocks, handed out per control period."""

from __future__ import annotations

import numpy as np


class GaussianStream:
    """Zero-mean Gaussian samples of one row per call, ``width`` values wide.

    Drawing one sample per call from numpy costs microseconds; this draws ``block`` rows at once
    and hands them out as Python floats. The sequence depends only on the generator's seed.

    Args:
        rng: the seeded generator this stream owns.
        sigma: standard deviation of each value.
        width: values per row (one per axis).
        block: rows drawn at a time.
    """

    def __init__(self, rng: np.random.Generator, sigma: float, width: int, block: int = 4096):
        self._rng, self._sigma, self._width, self._block = rng, sigma, width, block
        self._rows: list[list[float]] = []
        self._next = 0

    def row(self) -> list[float]:
        if self._next == len(self._rows):
            self._rows = (self._sigma * self._rng.standard_normal((self._block, self._width))).tolist()
            self._next = 0
        self._next += 1
        return self._rows[self._next - 1]


def child_generators(seed: int, n: int) -> list[np.random.Generator]:
    """``n`` independent generators derived from one seed (numpy SeedSequence.spawn)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]
