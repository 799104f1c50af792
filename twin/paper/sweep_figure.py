"""The figure of ``python -m twin.sweep``: one metric over the variations, one panel per controller.

A two-factor grid is a heat map, a single factor a curve over its values, anything else (Monte Carlo,
more factors) a scatter of the first two factors; the panels of a heat map or a scatter share one
colour scale, so a colour means one value in every panel. matplotlib is imported only when a figure
is drawn (the sweep starts without it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from twin.paper import labels

Values = Mapping[str, Sequence[tuple[tuple[tuple[str, float], ...], float]]]
"""Controller -> [(variant as ((factor, value), ...), the metric's value in SI, NaN for a failed run)]."""

MAX_ANNOTATED_CELLS = 100
"""Heat maps up to this many cells print each cell's value in it."""


def sweep_figure(names: Sequence[str], grid: bool, values: Values, metric: str, fmt: str = "png") -> bytes:
    """The file (format ``fmt``, one of twin.paper.labels.FORMATS) of :func:`draw`'s figure."""
    from twin.paper.figures import encode
    return encode(draw(names, grid, values, metric), fmt)


def draw(names: Sequence[str], grid: bool, values: Values, metric: str):
    """The figure of ``metric`` (a twin.sim.result metric name) over the variations ``names``;
    ``grid``: the variants are a grid (else Monte-Carlo samples)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label, scale = labels.metric(metric)
    fig, axes = plt.subplots(1, len(values), figsize=(4.8 * len(values) + 1.0, 4.2), squeeze=False,
                             layout="constrained")
    panels = [(np.array([[v for _, v in variant] for variant, _ in runs]),
               np.array([value for _, value in runs], dtype=float) * scale) for runs in values.values()]
    finite = np.concatenate([v[np.isfinite(v)] for _, v in panels])
    norm = matplotlib.colors.Normalize(*(finite.min(), finite.max()) if finite.size else (0.0, 1.0))
    mappable = None
    for ax, controller, (points, metric_values) in zip(axes[0], values, panels):
        if len(names) == 1:
            ax.plot(points[:, 0], metric_values, "o-" if grid else "o")
            ax.set_ylabel(label)
        elif grid and len(names) == 2:
            mappable = _heat_map(ax, points, metric_values, norm)
            ax.set_ylabel(labels.factor(names[1]))
        else:
            mappable = ax.scatter(points[:, 0], points[:, 1], c=metric_values, cmap="viridis", norm=norm, s=14)
            ax.set_ylabel(labels.factor(names[1]))
        ax.set_xlabel(labels.factor(names[0]))
        ax.set_title(labels.controller(controller), fontsize="small", wrap=True)
    if mappable is not None:
        fig.colorbar(mappable, ax=axes[0].tolist(), label=label)
    return fig


def _heat_map(ax, points: np.ndarray, metric_values: np.ndarray, norm):
    """Cells at the grid's values (the ticks), coloured by ``norm``; a failed run is a grey cell."""
    import matplotlib
    xs, ys = sorted(set(points[:, 0])), sorted(set(points[:, 1]))
    image = np.full((len(ys), len(xs)), np.nan)
    for (x, y), v in zip(points[:, :2], metric_values):
        image[ys.index(y), xs.index(x)] = v
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.75")
    mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(image), shading="flat", cmap=cmap, norm=norm)
    ax.set_xticks(xs, [f"{x:g}" for x in xs])
    ax.set_yticks(ys, [f"{y:g}" for y in ys])
    if image.size <= MAX_ANNOTATED_CELLS:
        for iy, y in enumerate(ys):
            for ix, x in enumerate(xs):
                value = image[iy, ix]
                text = f"{value:.3g}" if np.isfinite(value) else "failed"
                dark = not np.isfinite(value) or norm(value) > 0.6     # viridis is light at its top
                ax.text(x, y, text, ha="center", va="center", fontsize=7, color="k" if dark else "w")
    return mesh


def _edges(centres: list[float]) -> np.ndarray:
    """Cell edges around sorted grid values (a single value gets a cell of ±5 %)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        half = 0.05 * abs(c[0]) or 0.5
        return np.array([c[0] - half, c[0] + half])
    mid = (c[1:] + c[:-1]) / 2.0
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])
