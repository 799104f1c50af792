"""Seeded noise for the sensing and drive models, drawn a block of control periods at a time."""

from __future__ import annotations

import numpy as np


class SeededNoise:
    """Zero-mean Gaussian samples, one row of ``width`` values per control period.

    The sequence depends only on the generator's seed (rows drawn in blocks of any size follow
    each other as one long draw), and :meth:`reset` starts it again: a run of the same setup
    gives the same numbers however often it is repeated.

    Args:
        rng: the seeded generator this stream owns.
        sigma: standard deviation of each value (0: no noise, nothing is drawn).
        width: values per row (one per axis).
    """

    def __init__(self, rng: np.random.Generator, sigma: float, width: int):
        self._rng, self._sigma, self._width = rng, sigma, width
        self._start = rng.bit_generator.state

    @property
    def active(self) -> bool:
        return self._sigma > 0.0

    def reset(self) -> None:
        self._rng.bit_generator.state = self._start

    def rows(self, n: int) -> np.ndarray:
        """The next ``n`` rows (zeros, drawing nothing, when the noise is off)."""
        if not self.active:
            return np.zeros((n, self._width))
        return self._sigma * self._rng.standard_normal((n, self._width))


def child_generators(seed: int, n: int) -> list[np.random.Generator]:
    """``n`` independent generators derived from one seed (numpy SeedSequence.spawn)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]
