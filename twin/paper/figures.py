"""The figures of ``python -m twin.reproduce`` (matplotlib, Agg backend, no display needed), and how
every figure of the twin is encoded (:func:`encode`: PNG at :data:`~twin.paper.labels.DPI`, SVG, PDF).

Each drawing function draws one figure from recorded series (``{column: array}``, SI units, column names
as in twin.sim.rows) and writes it in the format its file's suffix names; the axis labels carry the units
shown (µm, mm, N), the legends the curves' names in words (twin.paper.labels).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from twin.paper.labels import DPI, FORMATS
from twin.plant.feed_drive import AXES

SIZE_IN = (8.0, 5.0)
"""Figure size [in]."""
MARKERS = ("o", "s", "^", "D", "v", "P")
"""Markers of the curves of a per-trial plot, in turn (told apart without colour)."""
STABLE_METADATA = {"png": {}, "svg": {"Date": None}, "pdf": {"CreationDate": None}}
"""Metadata per format: no creation date, so an unchanged figure is an unchanged file."""

plt.rcParams["svg.hashsalt"] = "feed-drive-twin"     # stable SVG element ids, for the same reason

Series = Mapping[str, np.ndarray]


def encode(fig, fmt: str) -> bytes:
    """The figure as a file of format ``fmt`` (one of FORMATS); closes it."""
    if fmt not in FORMATS:
        raise ValueError(f"figure format {fmt!r} is none of {', '.join(FORMATS)}")
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format=fmt, dpi=DPI, metadata=STABLE_METADATA[fmt])
    finally:
        plt.close(fig)
    return buffer.getvalue()


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(encode(fig, path.suffix.lstrip(".")))
    return path


LEGEND_CHARS_PER_IN = 14
"""About how many characters of a small-font legend fit in an inch of the figure's width."""


def _legend(fig) -> None:
    """One legend for the figure, below its panels (the names in words are too long to sit on a curve),
    in as many columns as its longest name lets fit across."""
    names = [label for ax in fig.axes for label in ax.get_legend_handles_labels()[1]]
    fits = int(fig.get_figwidth() * LEGEND_CHARS_PER_IN) // (max(map(len, names)) + 6)
    fig.legend(loc="outside lower center", fontsize="small", ncol=max(1, min(len(names), fits)), frameon=False)


def time_series(path: Path, title: str, curves: Mapping[str, Series], column: str, ylabel: str,
                scale: float = 1.0) -> Path:
    """One panel per axis: ``column`` (``x1/<column>``) times ``scale`` against time, one line per curve
    (named by its key)."""
    fig, panels = plt.subplots(len(AXES), 1, figsize=SIZE_IN, sharex=True, layout="constrained")
    for n, (ax, axis) in enumerate(zip(panels, AXES)):
        for label, series in curves.items():
            name = f"{axis}/{column}"
            if name in series:
                ax.plot(series["time_s"], series[name] * scale, lw=0.8, label=label if n == 0 else None)
        _panel(ax, axis, ylabel)
    panels[-1].set_xlabel("time t [s]")
    _legend(fig)
    fig.suptitle(title)
    return _save(fig, path)


def _panel(ax, axis: str, ylabel: str) -> None:
    ax.set_title(f"axis {axis}", loc="left", fontsize="small")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def per_trial(path: Path, title: str, panels: Sequence[tuple[str, Mapping[str, Sequence[float]]]],
              ylabel: str) -> Path:
    """One panel per entry of ``panels`` (axis name or "", {curve: value per trial}): a marker per trial,
    no line (the trials are separate runs, nothing lies between them)."""
    fig, axes = plt.subplots(len(panels), 1, figsize=SIZE_IN, sharex=True, layout="constrained", squeeze=False)
    for n, (ax, (axis, curves)) in enumerate(zip(axes[:, 0], panels)):
        for marker, (name, values) in zip(MARKERS, curves.items()):
            ax.plot(np.arange(1, len(values) + 1), values, marker=marker, ls="none", fillstyle="none",
                    label=name if n == 0 else None)
        if axis:
            _panel(ax, axis, ylabel)
        else:
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("trial (seed + 1)")
    axes[-1, 0].xaxis.get_major_locator().set_params(integer=True)
    _legend(fig)
    fig.suptitle(title)
    return _save(fig, path)


def circle(path: Path, title: str, curves: Mapping[str, Series], centre_m: tuple[float, float], radius_m: float,
           magnification: float) -> Path:
    """Left: the circle with each controller's radial error magnified; right: radial error [µm] over the angle."""
    fig, (polar, flat) = plt.subplots(1, 2, figsize=(10.0, 5.4), layout="constrained")
    theta = np.linspace(0.0, 2 * np.pi, 721)
    polar.plot(np.cos(theta), np.sin(theta), color="0.6", lw=0.8, label="reference circle")
    for label, s in curves.items():
        angle, radial = s["contour/angle_rad"], s["contour/radial_error_m"]
        r = 1.0 + radial * magnification / radius_m
        line, = polar.plot(r * np.cos(angle), r * np.sin(angle), lw=0.8, label=label)
        flat.plot(np.degrees(angle) % 360.0, radial * 1e6, ".", ms=1.5, color=line.get_color())
    polar.set_aspect("equal")
    polar.set_title(f"radial error × {magnification:g} (R = {radius_m * 1e3:g} mm, centre ({centre_m[0] * 1e3:g}, "
                    f"{centre_m[1] * 1e3:g}) mm)", fontsize="small")
    polar.set_xticks([])
    polar.set_yticks([])
    flat.set_xlabel("angle from +x1 [°]")
    flat.set_ylabel("radial error |p − c| − R [µm]")
    flat.set_xticks(range(0, 361, 90))
    flat.grid(alpha=0.3)
    _legend(fig)
    fig.suptitle(title)
    return _save(fig, path)
