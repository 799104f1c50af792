"""Elementwise maths the control laws are written against: Python floats or numpy arrays.

Each law is written once, against one of these namespaces, so that the same code runs a single
simulation on Python floats (cheap per call: a control period has a budget of a few
microseconds) and a batch of simulations on numpy arrays (one element per variant).
"""

from __future__ import annotations

import math

import numpy as np


class ScalarOps:
    """The helpers for Python floats."""

    abs = staticmethod(abs)
    cosh = staticmethod(math.cosh)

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


class ArrayOps:
    """The same helpers for numpy arrays (elementwise)."""

    abs = staticmethod(np.abs)
    cosh = staticmethod(np.cosh)
    sign = staticmethod(np.sign)
    clip = staticmethod(np.clip)
    where = staticmethod(np.where)
    maximum = staticmethod(np.maximum)


SCALAR = ScalarOps()
ARRAY = ArrayOps()
