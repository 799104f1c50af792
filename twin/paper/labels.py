"""What the figures say and how they are written: file formats, resolution, and the words for controllers,
plants, sweep factors and metrics.

No matplotlib here: the CLIs build their options from it at start-up, and the figures import matplotlib
only when they draw.
"""

from __future__ import annotations

from pathlib import Path

from twin.errors import TwinError
from twin.plant.factors import CONSTANT_PREFIX, DISTURBANCE, GAIN_PREFIX
from twin.plant.model_files import VARIANTS

FORMATS = ("png", "svg", "pdf")
"""File formats of the figures: PNG (raster, the default) or a vector format."""
DPI = 150
"""Resolution of the PNGs [dots per inch]: sharp enough to read the µm on a screen or in print."""

CONTROLLERS = {
    "asmc": "ASMC: adaptive sliding mode (prior work)",
    "asmcig": "ASMCIG: ASMC with λ raised to 2000",
    "smcu": "SMCU: sliding mode with uncertainty compensation",
    "asmcu": "ASMCU: adaptive sliding mode with uncertainty compensation (proposed)",
    "cascade": "P-PI cascade (baseline)",
    "open-loop": "open loop (current profile)",
}
"""Controller name -> the words a legend names it with."""

PLANT_FACTORS = {
    "inertia": "factor on the MJCF's masses and inertias (Je)",
    "carriage_mass": "factor on the MJCF's carriage mass",
    "rotor_inertia": "factor on the MJCF's rotor inertia",
    "friction": "factor on the MJCF's Coulomb friction",
    "damping": "factor on the MJCF's viscous damping",
    "stiffness": "factor on the MJCF's screw stiffness",
}
"""Sweep plant factor -> what it is (twin.plant.factors.PLANT_FACTORS has the long story)."""

METRICS = {
    "max_abs_error_m": "maximum |tracking error|, larger of the axes",
    "mean_abs_error_m": "mean |tracking error|, larger of the axes",
    "rms_error_m": "RMS tracking error, larger of the axes",
    "table_max_abs_error_m": "maximum |table position error|, larger of the axes",
    "table_mean_abs_error_m": "mean |table position error|, larger of the axes",
    "input_std_N": "standard deviation of the control input u, larger of the axes",
    "max_abs_current_A": "maximum |motor current|, larger of the axes",
    "energy_electrical_J": "electrical energy, both axes",
    "energy_no_regen_J": "electrical energy without regeneration, both axes",
    "energy_motion_J": "energy the motion needs (eq. 31), both axes",
}
"""Run metric (twin.sim.result; a per-axis one as the sweep plots it, the larger of the axes) -> its words."""

UNITS = {"m": ("µm", 1e6), "N": ("N", 1.0), "A": ("A", 1.0), "J": ("J", 1.0)}
"""SI unit suffix of a metric's name -> the unit it is shown in and the factor to it (errors in µm)."""


def controller(name: str) -> str:
    """A controller in words (its own name if it has no words)."""
    return CONTROLLERS.get(name, name)


def plant(variant: str) -> str:
    """A Fig. 16 plant variant (twin.plant.model_files.VARIANTS) in words: "Je +10 %, Be −10 %"."""
    je, be = VARIANTS[variant]
    return f"plant Je {_percent(je)}, Be {_percent(be)}"


def _percent(factor: float) -> str:
    return f"{(factor - 1.0) * 100:+.0f} %".replace("-", "−")


def factor(name: str) -> str:
    """The axis label of a sweep variation: its name and what it is."""
    if name == DISTURBANCE:
        return "disturbance d [N]"
    for prefix, whose in ((GAIN_PREFIX, "the preset's gain"), (CONSTANT_PREFIX, "the open constant")):
        if name.startswith(prefix):
            return f"{name}: factor on {whose} {name[len(prefix):]}"
    return f"{name}: {PLANT_FACTORS[name]}" if name in PLANT_FACTORS else name


def metric(name: str) -> tuple[str, float]:
    """Label (words and unit) and scale of a run metric."""
    suffix = name.rsplit("_", 1)[-1]
    unit, scale = UNITS.get(suffix, (suffix, 1.0))
    words = METRICS.get(name, name.removesuffix(f"_{suffix}").replace("_", " "))
    return f"{words} [{unit}]", scale


def figure_format(path: Path, fmt: str | None) -> str:
    """The format a figure file is written in: ``fmt`` (an option's), else the file's suffix if it is one
    of :data:`FORMATS`, else PNG. A suffix that is a format and contradicts ``fmt`` raises TwinError."""
    suffix = path.suffix.lower().lstrip(".")
    if fmt is None:
        return suffix if suffix in FORMATS else FORMATS[0]
    if suffix in FORMATS and suffix != fmt:
        raise TwinError(f"{path}: the name says {suffix}, --format says {fmt}; make them agree")
    return fmt
