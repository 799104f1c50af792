"""The figures of twin.reproduce and twin.sweep: PNG at 150 dpi or more, SVG and PDF as valid vector files,
shared colour scales and markers where a line would join what is separate, the reduced-run banner, and
reproduce's default folder in the working directory."""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from helpers import cli
from PIL import Image

from twin import reproduce, sweep
from twin.errors import TwinError
from twin.paper import figures, labels
from twin.paper.report import PAPER_TRIALS, TEMPLATES, reduced_banner
from twin.paper.sweep_figure import draw, sweep_figure

MIN_DPI = 150


def check_figure(content: bytes, fmt: str) -> None:
    """``content`` is a readable file of format ``fmt``: a PNG of at least MIN_DPI, an SVG document, a PDF."""
    if fmt == "png":
        with Image.open(io.BytesIO(content)) as image:
            assert image.format == "PNG"
            assert all(d >= MIN_DPI - 0.5 for d in image.info["dpi"]), image.info
            assert image.size[0] >= 5 * MIN_DPI          # the figures are at least 5 in wide
    elif fmt == "svg":
        root = ET.fromstring(content)
        assert root.tag == "{http://www.w3.org/2000/svg}svg"
        assert root.findall(".//{http://www.w3.org/2000/svg}path")    # drawn as vectors
    else:
        assert content.startswith(b"%PDF-") and content.rstrip().endswith(b"%%EOF")
        assert b"startxref" in content and b"/Type /Page" in content


def _series(t: np.ndarray) -> dict[str, np.ndarray]:
    return {"time_s": t, **{f"{a}/error_m": np.sin(t + i) * 1e-6 for i, a in enumerate(("x1", "x2"))},
            "contour/angle_rad": t, "contour/radial_error_m": np.cos(3 * t) * 1e-6}


@pytest.mark.parametrize("fmt", labels.FORMATS)
def test_every_kind_of_reproduce_figure_is_written_in_each_format(tmp_path, fmt):
    t = np.linspace(0.0, 2 * np.pi, 200)
    curves = {labels.controller("asmc"): _series(t), labels.controller("asmcu"): _series(t + 0.1)}
    written = [
        figures.time_series(tmp_path / f"ts.{fmt}", "time series", curves, "error_m", "e [µm]", 1e6),
        figures.per_trial(tmp_path / f"trials.{fmt}", "per trial", [("x1", {"A": [1.0, 2.0]}), ("x2", {"A": [3, 4]})],
                          "max |e| [µm]"),
        figures.circle(tmp_path / f"circle.{fmt}", "circle", curves, (0.0, 0.025), 0.025, 1000.0),
    ]
    for path in written:
        assert path.suffix == f".{fmt}"
        check_figure(path.read_bytes(), fmt)


def test_an_unchanged_vector_figure_is_an_unchanged_file():
    """No creation date and stable ids: regenerating the committed figures changes only what changed."""
    def svg() -> bytes:
        return sweep_figure(["inertia"], True, {"asmcu": [((("inertia", 1.0),), 1e-6), ((("inertia", 2.0),), 2e-6)]},
                            "max_abs_error_m", "svg")
    assert svg() == svg()


def test_trials_are_markers_not_a_line_joining_them(monkeypatch):
    monkeypatch.setattr(figures, "_save", lambda fig, path: fig)
    fig = figures.per_trial(Path("unused.png"), "t", [("", {"A": [1.0, 2.0, 3.0], "B": [2.0, 1.0, 2.0]})], "E [J]")
    lines = fig.axes[0].get_lines()
    assert len(lines) == 2 and all(line.get_linestyle() == "None" and line.get_marker() != "None" for line in lines)
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["A", "B"]


def _grid_values(offset: float) -> list:
    return [((("inertia", m), ("friction", f)), (m + f + offset) * 1e-6) for m in (0.8, 1.2) for f in (0.5, 1.0, 1.5)]


def test_a_sweep_heat_map_shares_one_colour_scale_and_ticks_the_grid_values():
    fig = draw(["inertia", "friction"], True, {"asmc": _grid_values(0.0), "asmcu": _grid_values(10.0)},
               "max_abs_error_m")
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    meshes = [ax.collections[0] for ax in panels]
    assert len(panels) == 2 and len(fig.axes) == 3       # two panels, one colour bar
    assert meshes[0].norm is meshes[1].norm
    assert (meshes[0].norm.vmin, meshes[0].norm.vmax) == pytest.approx((1.3, 12.7))    # over both panels
    for ax in panels:
        assert list(ax.get_xticks()) == [0.8, 1.2] and list(ax.get_yticks()) == [0.5, 1.0, 1.5]
        assert ax.get_xlabel() == "inertia: factor on the MJCF's masses and inertias (Je)"
    assert panels[1].get_title() == labels.controller("asmcu")
    assert "µm" in fig.axes[2].get_ylabel()


@pytest.mark.parametrize("fmt", labels.FORMATS)
def test_a_sweep_figure_is_written_in_each_format(fmt):
    failed = [*_grid_values(0.0)[:-1], (_grid_values(0.0)[-1][0], float("nan"))]    # a failed run: a grey cell
    check_figure(sweep_figure(["inertia", "friction"], True, {"asmc": failed, "asmcu": _grid_values(1.0)},
                              "max_abs_error_m", fmt), fmt)
    monte_carlo = [((("inertia", m), ("gain.k", k)), m * k) for m, k in ((0.8, 1.0), (1.1, 2.0), (1.3, 0.5))]
    check_figure(sweep_figure(["inertia", "gain.k"], False, {"asmcu": monte_carlo}, "energy_electrical_J", fmt), fmt)


def test_labels_say_what_a_factor_and_a_metric_are():
    assert labels.factor("gain.k") == "gain.k: factor on the preset's gain k"
    assert labels.factor("disturbance_N") == "disturbance d [N]"
    assert labels.metric("mean_abs_error_m") == ("mean |tracking error|, larger of the axes [µm]", 1e6)
    assert labels.metric("energy_motion_J")[0].endswith("[J]")
    assert labels.plant("je+10_be-10") == "plant Je +10 %, Be −10 %"


def test_a_figure_format_comes_from_the_option_or_the_suffix():
    assert labels.figure_format(Path("a.csv"), None) == "png"
    assert labels.figure_format(Path("a.SVG"), None) == "svg"
    assert labels.figure_format(Path("a"), "pdf") == "pdf"
    with pytest.raises(TwinError, match="--format says pdf"):
        labels.figure_format(Path("a.png"), "pdf")


def test_the_reduced_run_banner_is_there_only_for_reduced_runs():
    assert reduced_banner(None, PAPER_TRIALS) == ""
    for duration, seeds, needle in ((0.3, PAPER_TRIALS, "0.3 s"), (None, 2, "2 trials"), (1.0, 3, "3 trials")):
        text = reduced_banner(duration, seeds)
        assert "Reduced run" in text and "not comparable to the paper's full runs" in text and needle in text
    # at the top: between the title and the first paragraph
    title, banner, _ = (TEMPLATES / "results.md").read_text().split("\n", 2)
    assert title.startswith("# ") and banner == "${reduced_banner}"


def test_reproduce_writes_by_default_into_the_working_directory(tmp_path, monkeypatch):
    args = reproduce.build_parser().parse_args([])
    assert not args.out.is_absolute() and args.format == "png" and args.seeds == PAPER_TRIALS
    monkeypatch.chdir(tmp_path)
    assert args.out.resolve().parent == tmp_path
    assert Path(reproduce.__file__).resolve().parents[1] not in args.out.resolve().parents


@pytest.mark.parametrize(("command", "args"), [(reproduce, []), (sweep, ["--vary", "inertia=1"])],
                         ids=["reproduce", "sweep"])
def test_an_unknown_figure_format_is_a_one_line_usage_error(command, args, capsys):
    with pytest.raises(SystemExit) as stop:
        command.build_parser().parse_args([*args, "--format", "gif"])
    assert stop.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.slow
def test_a_reduced_reproduction_in_svg_lands_in_the_working_directory_with_its_banner(tmp_path):
    proc = cli("twin.reproduce", "--duration", "0.3", "--seeds", "2", "--format", "svg", "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "reproduction"
    text = (out / "results.md").read_text()
    assert "Reduced run" in text.split("Produced by")[0]
    svgs = sorted((out / "figures").iterdir())
    assert len(svgs) == 17 and all(p.suffix == ".svg" for p in svgs)
    for path in svgs:
        assert f"figures/{path.name}" in text
        check_figure(path.read_bytes(), "svg")


@pytest.mark.slow
@pytest.mark.parametrize(("args", "plot", "fmt"), [
    (["--format", "pdf"], "s.pdf", "pdf"),
    (["--plot", "map.svg"], "map.svg", "svg"),
    ([], "s.png", "png"),
])
def test_the_sweep_writes_its_plot_in_the_format_asked(tmp_path, args, plot, fmt):
    proc = cli("twin.sweep", "--vary", "inertia=0.8,1.2", "--vary", "friction=0.5,1.5", "--controller", "asmc", "asmcu",
               "--duration", "0.05", "--out", "s.csv", *args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    check_figure((tmp_path / plot).read_bytes(), fmt)


@pytest.mark.slow
def test_a_plot_name_that_contradicts_the_format_is_refused(tmp_path):
    proc = cli("twin.sweep", "--vary", "inertia=1", "--plot", "x.png", "--format", "svg", cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not list(tmp_path.iterdir())
