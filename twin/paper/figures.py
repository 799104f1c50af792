"""The PNG figures of ``python -m twin.reproduce`` (matplotlib, Agg backend, no display needed).

Each function draws one figure from recorded series (``{column: array}``, SI units, column names as
in twin.sim.rows) and writes it; micrometres appear only in the axis labels' scaling.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from twin.plant.feed_drive import AXES

DPI = 100
"""Resolution of the PNGs [dots per inch]: modest, the files are committed."""
SIZE_IN = (8.0, 5.0)
"""Figure size [in]."""

Series = Mapping[str, np.ndarray]


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def time_series(path: Path, title: str, curves: Mapping[str, Series], column: str, ylabel: str,
                scale: float = 1.0) -> Path:
    """One panel per axis: ``column`` (``x1/<column>``) times ``scale`` against time, one line per curve."""
    fig, panels = plt.subplots(len(AXES), 1, figsize=SIZE_IN, sharex=True, layout="constrained")
    for ax, axis in zip(panels, AXES):
        for label, series in curves.items():
            name = f"{axis}/{column}"
            if name in series:
                ax.plot(series["time_s"], series[name] * scale, lw=0.8, label=label)
        ax.set_ylabel(f"{axis}: {ylabel}")
        ax.grid(alpha=0.3)
    panels[0].legend(loc="upper right", fontsize="small", ncol=min(len(curves), 5))
    panels[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return _save(fig, path)


def per_trial(path: Path, title: str, panels: Sequence[tuple[str, Mapping[str, Sequence[float]]]],
              ylabel: str) -> Path:
    """One panel per entry of ``panels`` (panel label, {curve: value per trial}): markers over the trial number."""
    fig, axes = plt.subplots(len(panels), 1, figsize=SIZE_IN, sharex=True, layout="constrained", squeeze=False)
    for ax, (label, curves) in zip(axes[:, 0], panels):
        for name, values in curves.items():
            ax.plot(np.arange(1, len(values) + 1), values, marker="o", lw=1.0, label=name)
        ax.set_ylabel(f"{label}: {ylabel}" if label else ylabel)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize="small", ncol=3)
    axes[-1, 0].set_xlabel("trial")
    axes[-1, 0].xaxis.get_major_locator().set_params(integer=True)
    fig.suptitle(title)
    return _save(fig, path)


def circle(path: Path, title: str, curves: Mapping[str, Series], centre_m: tuple[float, float], radius_m: float,
           magnification: float) -> Path:
    """Left: the circle with each controller's radial error magnified; right: radial error [um] over the angle."""
    fig, (polar, flat) = plt.subplots(1, 2, figsize=(10.0, 4.6), layout="constrained")
    theta = np.linspace(0.0, 2 * np.pi, 721)
    polar.plot(np.cos(theta), np.sin(theta), color="0.6", lw=0.8, label="nominal")
    for label, s in curves.items():
        angle, radial = s["contour/angle_rad"], s["contour/radial_error_m"]
        r = 1.0 + radial * magnification / radius_m
        polar.plot(r * np.cos(angle), r * np.sin(angle), lw=0.8, label=label)
        flat.plot(np.degrees(angle) % 360.0, radial * 1e6, ".", ms=1.5, label=label)
    polar.set_aspect("equal")
    polar.set_title(f"radial error x {magnification:g} (R = {radius_m * 1e3:g} mm, centre {centre_m[0] * 1e3:g}, "
                    f"{centre_m[1] * 1e3:g} mm)", fontsize="small")
    polar.set_xticks([])
    polar.set_yticks([])
    polar.legend(loc="center", fontsize="x-small")
    flat.set_xlabel("angle from +x1 [deg]")
    flat.set_ylabel("radial error [um]")
    flat.set_xticks(range(0, 361, 90))
    flat.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)
