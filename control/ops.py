"""Elementwise maths the control laws are written against: Python floats or numpy arrays.

Each law is written once, against one of these namespaces, so that the same code runs a single
simulation on Python floats (cheap per call: a control period has a budget of a few
microseconds) and a batch of simulations on numpy arrays (one element per variant).

The two give bitwise the same numbers, so that a variant of a batch follows exactly the
trajectory it follows alone: +, -, *, /, abs, sign, floor, clip, where and maximum are exactly
rounded in both, but numpy's transcendental functions are its own (SIMD) code: its cosh differs
from the C library's in the last bit for about one argument in six here. The array cosh and sin
therefore map the ``math`` functions over the elements (about 0.1 us each).
"""

from __future__ import annotations

import math

import numpy as np


class ScalarOps:
    """The helpers for Python floats."""

    abs = staticmethod(abs)
    cosh = staticmethod(math.cosh)
    floor = staticmethod(math.floor)
    sin = staticmethod(math.sin)

    @staticmethod
    def sign(x: float) -> float:
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)

    @staticmethod
    def clip(x: float, lo: float, hi: float) -> float:
        return lo if x < lo else (hi if x > hi else x)

    @staticmethod
    def where(condition: bool, a: float, b: float) -> float:
        return a if condition else b

    @staticmethod
    def maximum(a: float, b: float) -> float:
        return a if a > b else b


def _elementwise(function):
    """``function`` (a ``math`` function) of every element of an array, as an array."""
    def apply(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.fromiter(map(function, x.ravel().tolist()), float, x.size).reshape(x.shape)
    apply.__name__ = function.__name__
    return apply


class ArrayOps:
    """The same helpers for numpy arrays (elementwise)."""

    abs = staticmethod(np.abs)
    cosh = staticmethod(_elementwise(math.cosh))
    floor = staticmethod(np.floor)
    sin = staticmethod(_elementwise(math.sin))
    sign = staticmethod(np.sign)
    clip = staticmethod(np.clip)
    where = staticmethod(np.where)
    maximum = staticmethod(np.maximum)


SCALAR = ScalarOps()
ARRAY = ArrayOps()
