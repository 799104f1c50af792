"""The compiled control period (twin.sim.kernel, control.jit): one loop, the same bits however it runs."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from control import CompiledAxis, CompiledController, CompiledLaw, Controller
from control import jit as jit_module
from control.jit import jit
from twin.sim.batch import run_batch
from twin.sim.rows import MemorySink
from twin.sim.simulation import RunConfig, build_controller, prepare, run


def _rows(config: RunConfig, controller=None) -> tuple[str, np.ndarray]:
    memory = MemorySink()
    setup = prepare(config)
    result = run(setup, [memory], controller(setup) if controller else None)
    return result.status, memory.table()


def _in_python(setup) -> Controller:
    """The built-in law, stepped through its Python interface: the interpreted block."""
    compiled = build_controller(setup)
    return Controller(compiled.name, compiled.axes, compiled.tracks_reference)


@pytest.mark.parametrize("controller", ["asmcu", "cascade"])
def test_a_law_stepped_from_python_gives_the_compiled_periods_bits(controller):
    """The same block run by Python (a law in Python) and compiled: every column of every period equal."""
    config = RunConfig(controller=controller, scenario="paper-experiment", duration_s=0.05)
    compiled_status, compiled = _rows(config)
    python_status, interpreted = _rows(config, _in_python)
    assert compiled_status == python_status == "ok"
    assert compiled.shape == interpreted.shape == (250, compiled.shape[1])
    np.testing.assert_array_equal(compiled, interpreted)


def test_batched_rows_are_the_single_runs_rows_bitwise():
    """Every row of every variant of a batch on 2 threads (3 variants: groups of 2 and 1) equals its run alone."""
    configs = [RunConfig(controller="asmcu", scenario="paper-experiment", duration_s=0.2, variation=v)
               for v in ((), (("inertia", 1.2),), (("friction", 0.8), ("gain.k", 1.5)))]
    memories = [MemorySink() for _ in configs]
    batched = run_batch(configs, nthread=2, sinks=lambda i: [memories[i]])
    for config, memory, result in zip(configs, memories, batched):
        status, alone = _rows(config)
        assert result.status == status == "ok"
        np.testing.assert_array_equal(memory.table(), alone)
    assert not np.array_equal(memories[0].table(), memories[1].table())


P_GAINS = np.dtype([("kp", "f8")])
P_STATE = np.dtype([("calls", "i8")])


@jit
def _p_step(g, st, data, x_r, v_r, a_r, x, v, out):
    st.calls += 1
    out[0] = x_r - x
    return g.kp * (x_r - x)


P_LAW = CompiledLaw("proportional", _p_step, P_GAINS, P_STATE)


class _PythonP:
    """The same law written in Python."""

    signal_names = ("e_m",)

    def __init__(self, kp):
        self.kp, self.e = kp, 0.0

    def reset(self):
        self.e = 0.0

    def update(self, x_r, v_r, a_r, x, v):
        self.e = x_r - x
        return self.kp * self.e

    def signals(self):
        return (self.e,)


def test_a_users_compiled_law_runs_in_the_compiled_block():
    """A CompiledLaw of the user's (its own dtypes and step) runs as the built-in ones do, and gives
    the rows of the same law written in Python."""
    def compiled(setup):
        return CompiledController("p", {a: CompiledAxis(P_LAW, {"kp": 3e4}, {"calls": 0}, ("e_m",))
                                        for a in ("x1", "x2")})

    def python(setup):
        return Controller("p", {a: _PythonP(3e4) for a in ("x1", "x2")})

    config = RunConfig(controller="cascade", duration_s=0.05)
    status_c, rows_c = _rows(config, compiled)
    status_p, rows_p = _rows(config, python)
    assert status_c == status_p == "ok"
    np.testing.assert_array_equal(rows_c, rows_p)


def test_two_laws_cannot_share_a_gains_dtype():
    from twin.sim.kernel import register
    with pytest.raises(ValueError, match="gains dtype of another law"):
        register(CompiledLaw("copy", jit(lambda g, st, data, x_r, v_r, a_r, x, v, out: 0.0), P_GAINS, P_STATE))


def test_the_cache_stamp_covers_every_compiled_module_and_only_those(tmp_path, monkeypatch):
    """An edit to a compiled module anywhere in control/ or twin/ changes the stamp (numba alone would
    only see the caller's file); an edit to a module without compiled code does not."""
    for package in ("control", "twin"):
        (tmp_path / package).mkdir()
    law = tmp_path / "control" / "law.py"
    law.write_text("from control.jit import jit\n")
    plain = tmp_path / "twin" / "cli.py"
    plain.write_text("print('hello')\n")
    monkeypatch.setattr(jit_module, "PROJECT_ROOT", tmp_path)
    stamp = jit_module.source_stamp.__wrapped__
    first = stamp()
    plain.write_text("print('hello, world')\n")
    assert stamp() == first
    law.write_text("from control.jit import jit\nX = 2\n")
    assert stamp() != first


def test_the_cache_falls_back_to_a_writable_directory(tmp_path, monkeypatch):
    """An unusable cache directory (here: below a file) is skipped for the next candidate."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv(jit_module.CACHE_ENV, str(blocker / "cache"))
    sources = tmp_path / "site-packages" / "control"
    sources.mkdir(parents=True)
    chosen = jit_module.cache_directory.__wrapped__(str(sources))
    assert chosen == sources / "__pycache__"
    monkeypatch.setenv(jit_module.CACHE_ENV, str(tmp_path / "cache"))
    assert jit_module.cache_directory.__wrapped__(str(sources)).parent == tmp_path / "cache"


@pytest.mark.slow
def test_a_cold_cache_says_it_compiles_once_and_a_warm_one_is_silent(tmp_path):
    """Cold: runs on two worker processes compile once, in the parent, and say so on one line. Warm: silent."""
    env = {**os.environ, jit_module.CACHE_ENV: str(tmp_path / "cache")}
    many = ("from twin.sim.simulation import RunConfig, run_many\n"
            "run_many([RunConfig(controller='cascade', duration_s=0.01, seed=s) for s in (0, 1)], processes=2)\n")
    command = [sys.executable, "-m", "twin.run", "--controller", "cascade", "--duration", "0.01", "--no-render"]
    cold = subprocess.run([sys.executable, "-c", many], capture_output=True, text=True, cwd=tmp_path, env=env,
                          timeout=300)
    warm = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert cold.returncode == warm.returncode == 0, cold.stderr + warm.stderr
    assert cold.stderr.count("compiling") == 1 and cold.stderr.count("\n") == 1
    assert "compiling" not in warm.stderr
    assert any((tmp_path / "cache").rglob("*.nbi"))
