"""Tracking metrics of a run, accumulated block by block (constant memory for long runs)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from twin.plant.feed_drive import CONTROL_PERIOD_S
from twin.sim.energy import ElectricalAxis, electrical_power_W, motion_power_W
from twin.sim.rows import Sink


class _Stats:
    """Running max|x|, mean|x|, RMS(x) and the standard deviation of x (Chan et al. merge)."""

    def __init__(self) -> None:
        self.n = 0
        self.max_abs = 0.0
        self.argmax_time = math.nan
        self.sum_abs = 0.0
        self.sum_sq = 0.0
        self.mean = 0.0
        self.m2 = 0.0

    def add(self, x: np.ndarray, t: np.ndarray) -> None:
        """Accumulate the samples ``x`` taken at times ``t`` [s]."""
        if x.size == 0:
            return
        nb = x.size
        mean_b = float(x.mean())
        m2_b = float(((x - mean_b) ** 2).sum())
        n = self.n + nb
        delta = mean_b - self.mean
        self.mean += delta * nb / n
        self.m2 += m2_b + delta * delta * self.n * nb / n
        self.n = n
        abs_x = np.abs(x)
        k = int(np.argmax(abs_x))
        if abs_x[k] > self.max_abs or self.n == nb:
            self.max_abs, self.argmax_time = float(abs_x[k]), float(t[k])
        self.sum_abs += float(abs_x.sum())
        self.sum_sq += float((x * x).sum())

    def mean_abs(self) -> float:
        return self.sum_abs / self.n if self.n else math.nan

    def rms(self) -> float:
        return math.sqrt(self.sum_sq / self.n) if self.n else math.nan

    def std(self) -> float:
        return math.sqrt(self.m2 / self.n) if self.n else math.nan


class MetricsSink(Sink):
    """Per-axis tracking metrics over the whole run.

    For each axis: max|e| (and when it happened), mean|e| and RMS(e) of the measured error (the
    paper's "Maximum" and "Average" are max|e| and mean|e|), the same of the true carriage error, the standard
    deviation of the force command u (population std), and the largest |current|.

    With the axes' electrical parameters it also integrates the energy of section IV, signed as in
    the paper (negative power while braking is regeneration), over each control period:

    - ``energy_electrical_J``: eqs. (27)-(28), (30) with the current the drive applied and the
      table's velocity: ``sqrt(3)*Pf*(I*Z + KE*xd)*I``;
    - ``energy_no_regen_J``: the same with the power clipped at 0 (a drive with a braking resistor);
    - ``energy_motion_J``: eq. (31) (corrected C6 term) of the reference motion, "from the motion
      trajectory": the energy the motion itself needs (no disturbance, no control effort; the
      true table never rests exactly, and its nm/s creep would keep eq. 31's Coulomb term on).

    Args:
        axes: axis names.
        electrical: axis name -> the plant's parameters for the energy model (twin.plant.feed_drive.AxisParams;
            None: no energy metrics).
        period_s: control period T [s], the integration step of the energies.
    """

    def __init__(self, axes: Sequence[str], electrical: dict[str, ElectricalAxis] | None = None,
                 period_s: float = CONTROL_PERIOD_S):
        self.axes = tuple(axes)
        self.electrical = electrical
        self.period_s = period_s

    def open(self, columns: Sequence[str], info: dict) -> None:
        super().open(columns, info)
        self._stats = {(axis, name): _Stats() for axis in self.axes
                       for name in ("error_m", "table_error_m", "force_cmd_N", "current_A")}
        self._cols = {key: self.index[f"{key[0]}/{key[1]}"] for key in self._stats}
        self._energy = {(axis, kind): 0.0 for axis in self.axes for kind in ("motion", "electrical", "no_regen")}
        self._saturated = dict.fromkeys(self.axes, 0)
        self._shortfall_sq = dict.fromkeys(self.axes, 0.0)

    def write(self, block: np.ndarray) -> None:
        t = block[:, self.index["time_s"]]
        for key, stats in self._stats.items():
            stats.add(block[:, self._cols[key]], t)
        if self.electrical is None:
            return
        for axis in self.axes:
            p = self.electrical[axis]
            vel = block[:, self.index[f"{axis}/table/vel_m_s"]]
            power = electrical_power_W(p, block[:, self.index[f"{axis}/current_A"]], vel)
            self._energy[axis, "electrical"] += float(power.sum()) * self.period_s
            self._energy[axis, "no_regen"] += float(np.maximum(power, 0.0).sum()) * self.period_s
            ref_vel, ref_acc = (block[:, self.index[f"{axis}/ref/{c}"]] for c in ("vel_m_s", "acc_m_s2"))
            self._energy[axis, "motion"] += float(motion_power_W(p, ref_vel, ref_acc).sum()) * self.period_s
            current = block[:, self.index[f"{axis}/current_A"]]
            self._saturated[axis] += int(np.count_nonzero(np.abs(current) >= p.current_limit_A * (1.0 - 1e-9)))
            shortfall = block[:, self.index[f"{axis}/force_cmd_N"]] - p.Kmu * current
            self._shortfall_sq[axis] += float((shortfall * shortfall).sum())

    @property
    def samples(self) -> int:
        """Number of control periods accumulated."""
        return next(iter(self._stats.values())).n

    def result(self) -> dict[str, dict[str, float]]:
        """Axis name -> metric name -> value (SI units, the names the metrics JSON uses)."""
        out = {}
        for axis in self.axes:
            e, et = self._stats[axis, "error_m"], self._stats[axis, "table_error_m"]
            u, i = self._stats[axis, "force_cmd_N"], self._stats[axis, "current_A"]
            out[axis] = {
                "max_abs_error_m": e.max_abs, "max_abs_error_time_s": e.argmax_time,
                "mean_abs_error_m": e.mean_abs(), "rms_error_m": e.rms(),
                "table_max_abs_error_m": et.max_abs, "table_mean_abs_error_m": et.mean_abs(),
                "table_rms_error_m": et.rms(),
                "input_std_N": u.std(), "max_abs_current_A": i.max_abs,
            }
            if self.electrical is not None:
                out[axis].update({f"energy_{kind}_J": self._energy[axis, kind]
                                  for kind in ("motion", "electrical", "no_regen")})
                n = self.samples
                out[axis]["saturated_fraction"] = self._saturated[axis] / n if n else math.nan
                out[axis]["force_shortfall_rms_N"] = math.sqrt(self._shortfall_sq[axis] / n) if n else math.nan
        return out
