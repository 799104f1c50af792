"""Run the feed-drive twin: ``python -m twin.run --controller asmcu``.

Prints a per-axis summary (errors in um) and optionally writes the metrics as JSON.
``--describe`` prints the lumped parameters the compiled model realises next to Table 1.
Every user error ends with one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import errno
import ipaddress
import math
import signal
import socket
import sys
import time
from pathlib import Path

import mujoco

from control import DEFAULT_PARAMS_FILE, OPEN_LOOP, PAPER_CONTROLLERS
from control.registry import controller_help, controller_option
from twin.cli import (
    EXIT_RUN_FAILED,
    EXIT_SIGNAL,
    EXIT_USAGE,
    Parser,
    add_condition_arguments,
    check_distinct_outputs,
    check_output_path,
    command_signals,
    condition_fields,
    condition_inputs,
    port,
    positive,
    write_json_atomic,
)
from twin.errors import TwinError
from twin.paper.numbers import PAPER_TABLE1_MOTORS
from twin.record.options import DEFAULT_GRPC_PORT, DEFAULT_WEB_PORT, LOOPBACK, RecordingOptions
from twin.record.render import DEFAULT_FRAME_HZ
from twin.record.timeseries import TimeseriesSink, timeseries_format
from twin.record.writer import open_recorders
from twin.sim.result import RunReport
from twin.sim.simulation import RunConfig, Setup, build_controller, prepare, run
from twin.startup import run_command


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m twin.run", description=__doc__.split("\n\n")[0])
    p.add_argument("--controller", type=controller_option(), default="asmcu", metavar="NAME|MODULE:CLASS",
                   help=f"control law: {controller_help()}; or {OPEN_LOOP}: the motor currents of --excitation "
                        "(default: %(default)s)")
    add_condition_arguments(p)
    p.add_argument("--excitation", type=Path, default=None, metavar="FILE.csv",
                   help=f"with --controller {OPEN_LOOP}: motor currents to apply, CSV columns t,i1,i2 (s, A), held "
                        "for each 0.2 ms period; the reference holds at home unless --trajectory is given, the "
                        "duration is the last time, no disturbance unless --disturbance is given (docs/frf.md)")
    p.add_argument("--metrics-json", type=Path, default=None, metavar="FILE", help="write the metrics as JSON")
    p.add_argument("--timeseries", type=Path, default=None, metavar="FILE.parquet|FILE.csv",
                   help="write every per-period signal, one row per control period, columns named as the Rerun "
                        "entity paths (needs pyarrow: the data extra; docs/observability.md)")
    p.add_argument("--describe", action="store_true",
                   help="print the model's lumped parameters next to Table 1 and exit")
    rec = p.add_argument_group("recording and viewing (docs/observability.md)")
    rec.add_argument("--rrd", type=Path, default=None, metavar="FILE", help="save a Rerun recording")
    rec.add_argument("--serve", action="store_true",
                     help="host a Rerun gRPC server and web viewer on 127.0.0.1 (see --bind), print the URL, "
                          "stream the run and keep serving until Ctrl-C")
    rec.add_argument("--bind", type=ip_address, default=LOOPBACK, metavar="ADDRESS",
                     help="the address --serve listens on (default: %(default)s, this machine only); 0.0.0.0 "
                          "serves the viewer and the run's data to anyone who can reach this machine, unencrypted "
                          "and without a password")
    rec.add_argument("--connect", nargs="?", const="", default=None, metavar="URL",
                     help="stream to a running Rerun viewer (default URL: Rerun's, rerun+http://127.0.0.1:9876/proxy)")
    rec.add_argument("--spawn", action="store_true", help="start a native Rerun viewer and stream to it")
    rec.add_argument("--realtime", action="store_true", help="pace the simulation to wall-clock time")
    rec.add_argument("--mcap", type=Path, default=None, metavar="FILE", help="record an MCAP file for Foxglove")
    rec.add_argument("--no-render", action="store_true", help="no camera frames in the recordings")
    rec.add_argument("--render-rate", type=positive("Hz"), default=DEFAULT_FRAME_HZ, metavar="HZ",
                     help="camera frames per simulated second (default: about %(default)g)")
    rec.add_argument("--grpc-port", type=port, default=DEFAULT_GRPC_PORT, metavar="PORT",
                     help="gRPC port of --serve and --spawn (default: %(default)s)")
    rec.add_argument("--web-port", type=port, default=DEFAULT_WEB_PORT, metavar="PORT",
                     help="HTTP port of the web viewer of --serve (default: %(default)s)")
    return p


def describe(setup: Setup) -> str:
    """The lumped parameters of the compiled model next to the nominal (Table 1) values."""
    lines = [f"model {setup.plant.path}  (sha256 {setup.plant.sha256[:12]}, timestep "
             f"{setup.plant.timestep_s * 1e3:g} ms, integrator {_integrator(setup)})",
             f"{'axis':<5}{'quantity':<22}{'model':>12}{'Table 1':>12}{'diff':>9}"]
    for p in setup.plant.params:
        nominal = setup.params.plant[p.name]
        motors = PAPER_TABLE1_MOTORS.get(p.name, {})
        for label, unit, model_value, table_value in (
                ("Je", "N s^2/m", p.Je, nominal.Je), ("Be", "N s/m", p.Be, nominal.Be),
                ("L", "N", p.L, nominal.L), ("Kmu", "N/A", p.Kmu, nominal.Kmu),
                ("KE", "V s/m", p.KE, motors.get("KE")), ("Z", "ohm", p.Z, motors.get("Z")),
                ("Pf", "", p.Pf, motors.get("Pf"))):
            label = f"{label} [{unit}]" if unit else label
            if table_value is None:         # an axis the paper's Table 1 does not list
                lines.append(f"{p.name:<5}{label:<22}{model_value:>12.4f}")
                continue
            diff = (model_value - table_value) / table_value * 100.0
            lines.append(f"{p.name:<5}{label:<22}{model_value:>12.4f}{table_value:>12.4f}{diff:>+8.2f}%")
        lines.append(f"{p.name:<5}{'lead [mm]':<22}{p.lead_m * 1e3:>12.4f}")
        lines.append(f"{p.name:<5}{'kt [N m/A]':<22}{p.kt:>12.5f}")
        lines.append(f"{p.name:<5}{'current limit [A]':<22}{p.current_limit_A:>12.3f}"
                     f"   (force limit {p.force_limit_N:.0f} N)")
        lines.append(f"{p.name:<5}{'travel [mm]':<22}{p.travel_m[0] * 1e3:>12.1f}{p.travel_m[1] * 1e3:>12.1f}")
    lines.append("beyond eq. (3):")
    lines += [f"{axis:<5}{element}: {value}" for axis, element, value in setup.plant.elements()]
    return "\n".join(lines)


def _integrator(setup: Setup) -> str:
    return mujoco.mjtIntegrator(setup.plant.model.opt.integrator).name[6:].lower()


def summary(report: RunReport) -> str:
    """Per-axis table of the metrics, errors in um."""
    d = report.description
    gains = f"gains {d['preset']}, " if d["controller"] in PAPER_CONTROLLERS else ""
    head = (f"{d['controller']} in {d['scenario']} on '{d['trajectory']}', "
            f"{report.simulated_s:.3f} s simulated, d = {', '.join(f'{f:g}' for f in d['disturbance_N'])} N, "
            f"{gains}profile {d['profile']}, status {report.status}\n"
            f"model {d['model']['path']} (sha256 {d['model']['sha256'][:12]}), parameters {_params_text(d)}")
    cols = (("max|e| um", "max_abs_error_m", 1e6), ("mean|e| um", "mean_abs_error_m", 1e6),
            ("rms(e) um", "rms_error_m", 1e6), ("table max um", "table_max_abs_error_m", 1e6),
            ("table mean um", "table_mean_abs_error_m", 1e6), ("std(u) N", "input_std_N", 1.0),
            ("max|i| A", "max_abs_current_A", 1.0), ("E elec J", "energy_electrical_J", 1.0),
            ("E eq31 J", "energy_motion_J", 1.0))
    lines = [head, "axis" + "".join(f"{c[0]:>15}" for c in cols)]
    for axis in report.axes:
        lines.append(f"{axis:<4}" + "".join(f"{_cell(report.metric(key, axis), scale):>15}" for _, key, scale in cols))
    lines.append(f"total energy: electrical {report.energy_J('electrical'):.3f} J (without regeneration "
                 f"{report.energy_J('no_regen'):.3f} J), motion eq. (31) {report.energy_J('motion'):.3f} J")
    return "\n".join(lines)


def _params_text(description: dict) -> str:
    """The parameter file of a run, and what it is layered on (twin.sim.params.load_params)."""
    path = description["params"]["path"]
    return path if Path(path).resolve() == DEFAULT_PARAMS_FILE.resolve() else f"{path} on the shipped file"


def _cell(value: float | None, scale: float) -> str:
    """A summary number: four decimals, or six significant digits when that does not fit."""
    if value is None or not math.isfinite(value):
        return "-"
    text = f"{value * scale:.4f}"
    return text if len(text) <= 13 else f"{value * scale:.6g}"


def ip_address(text: str) -> str:
    """An argparse type: an IPv4 or IPv6 address (``--bind``)."""
    try:
        return str(ipaddress.ip_address(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an IP address: {text!r} (127.0.0.1 is this machine only)") from None


def check_port_free(port: int, option: str, bind: str = LOOPBACK) -> None:
    """Refuse a port another program already listens on, on ``bind`` or on the loopback of either IP
    version (raises TwinError)."""
    for family, host in {(socket.AF_INET, "127.0.0.1"), (socket.AF_INET6, "::1"),
                         (socket.AF_INET6 if ":" in bind else socket.AF_INET, bind)}:
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # a socket in TIME_WAIT is free
            try:
                probe.bind((host, port))
            except OSError as exc:
                if family == socket.AF_INET6 and host == "::1" and exc.errno == errno.EADDRNOTAVAIL:
                    continue       # no IPv6 loopback here: nothing can listen on it
                raise TwinError(f"port {port} is not free on {host} ({exc.strerror or exc}); choose another "
                                f"with {option}") from None


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.controller == OPEN_LOOP and args.excitation is None:
        parser.error(f"--controller {OPEN_LOOP} needs --excitation FILE.csv (columns t,i1,i2: s, A)")
    if args.excitation is not None and args.controller != OPEN_LOOP:
        parser.error(f"--excitation drives the axes open loop: it needs --controller {OPEN_LOOP}")
    config = RunConfig(controller=args.controller, excitation=args.excitation, **condition_fields(args))
    if args.serve and args.spawn:
        parser.error("--serve and --spawn both host a viewer on the gRPC port; choose one")
    if args.describe and (args.rrd or args.mcap or args.timeseries or args.metrics_json or args.serve or args.spawn
                          or args.connect is not None):
        parser.error("--describe runs nothing to record or measure; drop the recording and metrics options")
    kinds = {".rrd": "a Rerun", ".mcap": "an MCAP"}
    for option, path, own, other in (("--rrd", args.rrd, ".rrd", ".mcap"), ("--mcap", args.mcap, ".mcap", ".rrd")):
        if path is not None and path.suffix.lower() == other:     # the other format's name: surely a slip
            parser.error(f"{option} writes {kinds[own]} file, but {path} is named like {kinds[other]} file; "
                         f"name it *{own}")
    options = RecordingOptions(rrd=args.rrd, mcap=args.mcap, serve=args.serve, connect=args.connect,
                               spawn=args.spawn, realtime=args.realtime, render=not args.no_render,
                               frame_hz=args.render_rate, grpc_port=args.grpc_port, web_port=args.web_port,
                               bind=args.bind)
    restore_signals = command_signals()
    report: RunReport | None = None
    try:
        if args.timeseries is not None:
            timeseries_format(args.timeseries)
        check_distinct_outputs({"--metrics-json": args.metrics_json, "--rrd": args.rrd, "--mcap": args.mcap,
                                "--timeseries": args.timeseries},
                               {**condition_inputs(args), "--excitation": args.excitation})
        for path in (args.metrics_json, args.rrd, args.mcap, args.timeseries):
            if path is not None:
                check_output_path(path)
        if options.serve:
            check_port_free(options.grpc_port, "--grpc-port", options.bind)
            check_port_free(options.web_port, "--web-port", options.bind)
        setup = prepare(config)
        if args.describe:
            print(describe(setup))
            return 0
        controller = build_controller(setup)
        params_path = args.params or DEFAULT_PARAMS_FILE
        output_errors: list[str] = []
        series = ([TimeseriesSink(args.timeseries, {p.name: p for p in setup.plant.params})]
                  if args.timeseries is not None else [])   # here, not in the writer: the rows the metrics see
        if options.any:
            try:
                recorders = open_recorders(setup, options, controller.signal_names, params_path.read_text())
            except (OSError, RuntimeError) as exc:  # a recorder that cannot start (a port, a viewer)
                raise TwinError(f"cannot start the recorders: {' '.join(str(exc).split())}") from None
            if recorders.viewer_url:
                print(f"Rerun web viewer: {recorders.viewer_url}", flush=True)
            try:
                report = run(setup, [*recorders.sinks, *series], controller, recorders.block_steps)
            except BaseException:       # a signal before the loop took over: the writer must not wait forever
                recorders.close()
                raise
            recorders.close()
            output_errors = list(recorders.errors)
        else:
            report = run(setup, series, controller)
        output_errors += [error for sink in series for error in sink.errors]
        if args.metrics_json is not None:
            try:
                write_json_atomic(args.metrics_json, report.to_json())
            except OSError as exc:      # checked before the run, so the run (and its recordings) stand: exit 1
                output_errors.append(f"{args.metrics_json}: cannot write metrics ({exc.strerror or exc})")
    except TwinError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:    # a signal outside the loop: while loading (nothing ran), or after it
        when = "before the run" if report is None else "after the run, before its metrics were written"
        print(f"{parser.prog}: interrupted by {getattr(exc, 'signal_name', 'SIGINT')} {when}", file=sys.stderr)
        return EXIT_SIGNAL[getattr(exc, "signal_name", "SIGINT")]
    finally:
        restore_signals()
    print(summary(report))
    for error in output_errors:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
    for k, (axis, m) in enumerate(report.axes.items()):
        if report.ok and m.saturated_fraction > 0.0:
            print(f"{parser.prog}: warning: the current of axis {k + 1} ({axis}) was at the drive's limit in "
                  f"{m.saturated_fraction * 100:.2f} % of the periods", file=sys.stderr)
    if report.status == "interrupted":
        print(f"{parser.prog}: {report.message}", file=sys.stderr)
        return EXIT_SIGNAL[report.signal or "SIGINT"]
    if report.signal is not None:       # it came after the last period: the run and its outputs are whole
        print(f"{parser.prog}: interrupted by {report.signal} as the run finished; its outputs are complete "
              f"(status {report.status})", file=sys.stderr)
        return EXIT_SIGNAL[report.signal]
    if not report.ok:
        print(f"{parser.prog}: error: {report.message}", file=sys.stderr)
        return EXIT_RUN_FAILED
    if output_errors:
        return EXIT_RUN_FAILED
    if options.serve:
        print("serving the recording; Ctrl-C to stop", flush=True)
        signal.signal(signal.SIGINT, signal.default_int_handler)    # Ctrl-C ends the serving: a normal end
        try:
            while True:          # short sleeps: a signal delivered to one of Rerun's threads still
                time.sleep(0.2)  # reaches the main thread's handler at the next wake-up
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    run_command(main)
