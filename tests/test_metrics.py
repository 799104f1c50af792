"""Metrics accumulated block by block equal the same statistics over the whole run."""

from __future__ import annotations

import numpy as np
import pytest

from twin.sim.metrics import MetricsSink
from twin.sim.rows import run_columns


def test_block_metrics_equal_whole_run_statistics():
    rng = np.random.default_rng(1)
    columns = run_columns(("x1", "x2"), ())
    data = rng.normal(size=(12345, len(columns)))
    data[:, columns.index("x1/force_cmd_N")] += 500.0      # a large mean must not spoil the std
    sink = MetricsSink(("x1", "x2"))
    sink.open(columns, {})
    for start in range(0, len(data), 1000):
        sink.write(data[start:start + 1000])
    m = sink.result()
    for axis in ("x1", "x2"):
        e = data[:, columns.index(f"{axis}/error_m")]
        et = data[:, columns.index(f"{axis}/table_error_m")]
        u = data[:, columns.index(f"{axis}/force_cmd_N")]
        assert m[axis]["max_abs_error_m"] == np.abs(e).max()
        assert m[axis]["max_abs_error_time_s"] == data[np.argmax(np.abs(e)), 0]
        assert m[axis]["mean_abs_error_m"] == pytest.approx(np.abs(e).mean(), rel=1e-12)
        assert m[axis]["rms_error_m"] == pytest.approx(np.sqrt((e ** 2).mean()), rel=1e-12)
        assert m[axis]["table_mean_abs_error_m"] == pytest.approx(np.abs(et).mean(), rel=1e-12)
        assert m[axis]["input_std_N"] == pytest.approx(u.std(), rel=1e-10)
    assert sink.samples == len(data)
