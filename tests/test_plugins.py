"""Controllers from outside the package (control.plugins): found by spec or entry point, checked
against the protocol, run by the loop, named in what a run writes, and every mistake one line."""

from __future__ import annotations

import argparse
import json
import math
import os
import textwrap
from pathlib import Path

import pytest
from helpers import REPO, cli, run_cli
from mcap.reader import make_reader

from control import AxisController, Controller
from control.plugins import ENTRY_POINT_GROUP, AxisLaw, PluginError, installed, load
from control.registry import controller_names, controller_option
from twin.errors import ParameterError
from twin.sim.loop import CONTROL_PERIOD_S
from twin.sim.simulation import RunConfig, build_controller, describe_run, prepare, run

EXAMPLE = "examples/pd_feedforward.py:PDFeedforward"

LAWS = textwrap.dedent('''
    import math
    import sys
    sys.path.insert(0, {examples!r})
    from pd_feedforward import PDFeedforward

    class RaisesAtHalfASecond(PDFeedforward):
        def update(self, t_s, x_r, v_r, a_r, x, v):
            if t_s >= 0.1:
                raise RuntimeError("gain table exhausted\\nsecond line")
            return super().update(t_s, x_r, v_r, a_r, x, v)

    class ExitsAtATenth(PDFeedforward):
        error = SystemExit
        def update(self, t_s, x_r, v_r, a_r, x, v):
            if t_s >= 0.1:
                raise self.error(3)
            return super().update(t_s, x_r, v_r, a_r, x, v)

    class InterruptsAtATenth(ExitsAtATenth):
        error = KeyboardInterrupt

    class ClosesAtATenth(ExitsAtATenth):
        error = GeneratorExit

    class NaNAfterATenth(PDFeedforward):
        def update(self, t_s, x_r, v_r, a_r, x, v):
            return math.nan if t_s >= 0.1 else super().update(t_s, x_r, v_r, a_r, x, v)

    class TwoForces(PDFeedforward):
        def update(self, t_s, x_r, v_r, a_r, x, v):
            return (0.0, 0.0)

    class WrongSignals(PDFeedforward):
        def signals(self):
            return (1.0,)

    class BadConstructor:
        def __init__(self, axis):
            raise ValueError("no gains for " + axis.axis)
        def update(self, t_s, x_r, v_r, a_r, x, v):
            return 0.0

    class NoTime:
        def __init__(self, axis):
            pass
        def update(self, x_r, v_r, a_r, x, v):
            return 0.0

    class NoReset(PDFeedforward):
        built = 0
        def __init__(self, axis, **params):
            super().__init__(axis, **params)
            type(self).built += 1

    not_a_class = 3
''')


@pytest.fixture(autouse=True)
def fresh_plugins():
    """Each test resolves its specs afresh (load caches them per process)."""
    load.cache_clear()
    yield
    load.cache_clear()


@pytest.fixture
def laws(tmp_path) -> Path:
    path = tmp_path / "laws.py"
    path.write_text(LAWS.format(examples=str(REPO / "examples")))
    return path


def _dist(root: Path, name: str = "tiny-pd", target: str = "tiny_pd:TinyPD") -> Path:
    """A minimal installed distribution in ``root`` declaring controller ``name`` (what pip leaves behind)."""
    (root / "tiny_pd.py").write_text(textwrap.dedent('''
        class TinyPD:
            """A PD without feedforward, from an installed package."""
            def __init__(self, axis):
                self.kp, self.kd = axis.nominal.Je * 1.0e5, axis.nominal.Je * 600.0
            def update(self, t_s, x_r, v_r, a_r, x, v):
                return self.kp * (x_r - x) + self.kd * (v_r - v)
    '''))
    info = root / "tiny_pd-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tiny-pd\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{name} = {target}\n")
    return root


def _short(controller: str, **fields) -> RunConfig:
    return RunConfig(controller=controller, duration_s=0.2, **fields)


def test_the_example_is_a_controller_class_with_its_parameters_and_signals():
    plugin = load(EXAMPLE)
    assert plugin.parameters == {"bandwidth_hz": 30.0, "damping_ratio": 1.0}
    assert plugin.signal_names == ("feedforward_N", "feedback_N")
    assert isinstance(plugin.cls.__new__(plugin.cls), AxisLaw)


def test_the_example_tracks_and_names_itself_in_the_metrics_and_recorded_columns():
    report = run(prepare(_short(EXAMPLE)), keep_series=True)
    assert report.ok, report.message
    assert report.description["controller"] == EXAMPLE
    assert report.description["controller_plugin"]["class"] == "PDFeedforward"
    assert report.description["controller_plugin"]["parameters"]["bandwidth_hz"] == 30.0
    assert max(report.metric("max_abs_error_m", a) for a in report.axes) < 20e-6
    assert max(abs(report.series["x2/ctrl/feedback_N"])) > 0.0


def test_a_module_spec_is_imported(tmp_path, monkeypatch):
    (tmp_path / "my_laws.py").write_text(f"import sys\nsys.path.insert(0, {str(REPO / 'examples')!r})\n"
                                         "from pd_feedforward import PDFeedforward as Mine\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert run(prepare(_short("my_laws:Mine"))).ok


def test_an_installed_entry_point_is_a_controller_name(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(_dist(tmp_path)))
    assert "tiny-pd" in installed() and "tiny-pd" in controller_names()
    assert controller_option()("tiny-pd") == "tiny-pd"
    report = run(prepare(_short("tiny-pd")))
    assert report.ok and report.description["controller"] == "tiny-pd"
    assert report.description["controller_plugin"]["module"] == "tiny_pd"


@pytest.mark.parametrize(("spec", "says"), [
    ("no_such_module_here:X", "no module named 'no_such_module_here'"),
    ("missing.py:X", "missing.py: no such file"),
    ("{laws}:Absent", "has no class 'Absent'"),
    ("{laws}:not_a_class", "is a int, not a controller class"),
    ("{laws}:NoTime", "update must take (t_s, x_r, v_r, a_r, x, v)"),
    ("json:JSONDecoder", "is a class without update(), not a controller class"),
    ("control.smc:SlidingModeAxis", "is a control.AxisController"),
    ("nothing-installed-so", "unknown controller 'nothing-installed-so'"),
    (":X", "MODULE:CLASS or path/to/file.py:CLASS"),
])
def test_a_bad_spec_is_refused_in_one_line(laws, spec, says):
    with pytest.raises(PluginError) as caught:
        load(spec.format(laws=laws))
    assert says in str(caught.value) and "\n" not in str(caught.value)
    with pytest.raises(argparse.ArgumentTypeError):
        controller_option()(spec.format(laws=laws))


def test_the_sweep_option_refuses_the_open_loop():
    with pytest.raises(argparse.ArgumentTypeError, match="invalid choice: 'open-loop'"):
        controller_option(open_loop=False)("open-loop")


@pytest.mark.parametrize(("law", "says"), [
    ("BadConstructor", "building the law of axis x1 raised ValueError: no gains for x1"),
    ("TwoForces", "axis x1: update returned a tuple, not one number"),
    ("WrongSignals", "signals() returned 1 values for 2 signal_names"),
])
def test_a_law_that_breaks_the_protocol_is_refused_before_the_run(laws, law, says):
    with pytest.raises(ParameterError) as caught:
        build_controller(prepare(_short(f"{laws}:{law}")))
    assert says in str(caught.value) and "\n" not in str(caught.value)


def test_a_law_that_raises_stops_the_run_there_naming_itself_with_the_rows_so_far(laws):
    spec = f"{laws}:RaisesAtHalfASecond"
    report = run(prepare(_short(spec)), keep_series=True)
    assert report.status == "diverged"
    assert report.message == (f"{spec} failed in update at t = 0.1000 s (axis x1): "
                              "RuntimeError: gain table exhausted")
    assert report.periods == round(0.1 / CONTROL_PERIOD_S) == len(report.series["time_s"])
    assert all(math.isfinite(v) for v in report.series["x1/force_cmd_N"])


@pytest.mark.parametrize(("law", "raised"), [("ExitsAtATenth", "SystemExit"),
                                            ("InterruptsAtATenth", "KeyboardInterrupt"),
                                            ("ClosesAtATenth", "GeneratorExit")])
def test_a_law_that_exits_or_interrupts_is_its_own_failure_not_the_commands(laws, law, raised):
    """sys.exit(), a KeyboardInterrupt or a GeneratorExit raised inside update is the law's failure like any
    other (no signal came: the loop defers the real ones), never an exit of the command or an interrupt."""
    spec = f"{laws}:{law}"
    report = run(prepare(_short(spec)))
    assert report.status == "diverged" and report.signal is None
    assert report.message == f"{spec} failed in update at t = 0.1000 s (axis x1): {raised}: 3"


def test_a_law_that_returns_nan_is_a_divergence(laws):
    report = run(prepare(_short(f"{laws}:NaNAfterATenth")))
    assert report.status == "diverged" and "force command of axis 1 is nan" in report.message
    assert report.periods == round(0.1 / CONTROL_PERIOD_S)


def test_a_law_without_reset_is_built_afresh_for_every_run(laws):
    setup = prepare(_short(f"{laws}:NoReset"))
    controller = build_controller(setup)
    cls = load(f"{laws}:NoReset").cls
    built = cls.built
    first, second = run(setup, controller=controller), run(setup, controller=controller)
    assert cls.built == built + 2              # one fresh law per axis for the second run
    assert first.axes == second.axes


class _Hold(AxisController):
    def reset(self) -> None:
        pass

    def update(self, x_r, v_r, a_r, x, v) -> float:
        return 0.0


def test_a_controller_passed_in_is_the_one_the_run_names():
    setup = prepare(_short("asmcu"))
    assert describe_run(setup, Controller("hold", {"x1": _Hold(), "x2": _Hold()}))["controller"] == "hold"


@pytest.mark.slow
def test_the_example_through_the_cli_names_itself_in_the_summary_metrics_and_mcap(tmp_path):
    metrics, mcap = tmp_path / "m.json", tmp_path / "r.mcap"
    proc = run_cli("--controller", EXAMPLE, "--duration", "0.3", "--metrics-json", str(metrics),
                   "--mcap", str(mcap), "--no-render")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{EXAMPLE} in paper-sim")
    assert json.loads(metrics.read_text())["controller"] == EXAMPLE
    with mcap.open("rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert meta["run"]["controller"] == EXAMPLE
    assert json.loads(meta["run"]["controller_plugin"])["signals"] == ["feedforward_N", "feedback_N"]


@pytest.mark.slow
def test_an_installed_controller_is_in_the_help_and_runs_by_name(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(_dist(tmp_path)), os.environ.get("PYTHONPATH", "")]),
           "COLUMNS": "1000"}             # argparse would break the name at its hyphen
    assert "tiny-pd" in cli("twin.run", "--help", env=env).stdout
    proc = cli("twin.run", "--controller", "tiny-pd", "--duration", "0.2", env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("tiny-pd in paper-sim")


@pytest.mark.slow
@pytest.mark.parametrize("spec", ["no_such_module_here:X", "missing.py:X", "{laws}:Absent", "{laws}:not_a_class",
                                  "{laws}:BadConstructor", "{laws}:TwoForces"])
def test_a_bad_controller_through_the_cli_is_one_line_and_exit_2(laws, tmp_path, spec):
    metrics = tmp_path / "m.json"
    proc = run_cli("--controller", spec.format(laws=laws), "--duration", "0.2", "--metrics-json", str(metrics))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not metrics.exists()


@pytest.mark.slow
def test_a_raising_controller_through_the_cli_is_one_line_exit_1_and_keeps_what_ran(laws, tmp_path):
    spec = f"{laws}:RaisesAtHalfASecond"
    metrics, mcap = tmp_path / "m.json", tmp_path / "r.mcap"
    proc = run_cli("--controller", spec, "--duration", "0.3", "--metrics-json", str(metrics), "--mcap", str(mcap),
                   "--no-render")
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [
        f"python -m twin.run: error: {spec} failed in update at t = 0.1000 s (axis x1): "
        "RuntimeError: gain table exhausted"]
    written = json.loads(metrics.read_text())
    assert written["status"] == "diverged" and written["simulated_s"] == pytest.approx(0.1)
    with mcap.open("rb") as fh:
        assert {m.name: m.metadata for m in make_reader(fh).iter_metadata()}["status"]["status"] == "diverged"


@pytest.mark.slow
def test_a_sweep_runs_a_plugin_variant_by_variant(tmp_path):
    out = tmp_path / "s.csv"
    proc = cli("twin.sweep", "--controller", EXAMPLE, "--vary", "inertia=0.9,1.1", "--duration", "0.2",
               "--out", str(out), "--plot", str(tmp_path / "s.png"))
    assert proc.returncode == 0, proc.stderr
    rows = out.read_text().splitlines()[1:]
    assert len(rows) == 2 and all(r.startswith(f"{EXAMPLE},") and ",ok," in r for r in rows)


def test_a_parameter_files_plugin_table_sets_the_declared_parameters(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[plugin]\nbandwidth_hz = 60.0\n")
    config = _short(str(REPO / EXAMPLE), params=path)
    setup = prepare(config)
    controller = build_controller(setup)
    assert controller.plugin.parameters == {"bandwidth_hz": 60.0, "damping_ratio": 1.0}
    assert describe_run(setup, controller)["controller_plugin"]["parameters"]["bandwidth_hz"] == 60.0
    faster, default = run(setup), run(prepare(_short(str(REPO / EXAMPLE))))
    assert faster.axes["x1"].max_abs_error_m < default.axes["x1"].max_abs_error_m
    path.write_text("[plugin]\nbandwith_hz = 60.0\n")
    with pytest.raises(ParameterError, match=r"\[plugin\] bandwith_hz is not one of its parameters \(it declares "
                                             r"bandwidth_hz, damping_ratio\)"):
        build_controller(prepare(config))
    path.write_text("[plugin]\nbandwidth_hz = \"fast\"\n")
    with pytest.raises(ParameterError, match=r"\[plugin\] bandwidth_hz must be a finite number"):
        prepare(config)
