"""The twin from a notebook: run ASMC and ASMCU, compare their errors, look at the signals, sweep the
carriages' mass.

Each ``# %%`` is a cell (Jupyter with jupytext, VS Code, Spyder); ``python examples/notebook.py`` runs
them all (about 5 s). The API is in docs/api.md.
"""

# %% The paper's simulation (Table 4's conditions): ASMC, the prior work, and ASMCU, the proposal
import numpy as np

import twin

runs = {name: twin.simulate(controller=name) for name in ("asmc", "asmcu")}
for name, r in runs.items():
    print(f"{name:6} {r.status:4}  max|e| x1 {r.metric('max_abs_error_m', 'x1') * 1e6:7.3f} um, "
          f"x2 {r.metric('max_abs_error_m', 'x2') * 1e6:7.3f} um, "
          f"energy {r.metric('energy_electrical_J'):.2f} J")

# %% How much smaller ASMCU's maximum error is, per axis (python -m twin.reproduce sets this against the paper)
for axis in ("x1", "x2"):
    asmc, asmcu = (runs[name].metric("max_abs_error_m", axis) for name in ("asmc", "asmcu"))
    print(f"{axis}: ASMCU's max|e| is {(1 - asmcu / asmc) * 100:.1f} % below ASMC's")

# %% The signals: numpy arrays named as in Rerun and in `python -m twin.run --timeseries`
asmcu = runs["asmcu"]
t, e = asmcu["sim_time_s"], asmcu["x1/error_m"]
worst = np.argmax(np.abs(e))
print(f"x1's worst error, {e[worst] * 1e6:+.3f} um, at t = {t[worst]:.4f} s, with u = "
      f"{asmcu['x1/force_cmd_N'][worst]:.1f} N and k_hat = {asmcu['x1/ctrl/k_hat_1_s'][worst]:.1f} 1/s")
assert np.abs(e).max() == asmcu.metric("max_abs_error_m", "x1")     # the metrics come from these samples

# %% As a DataFrame (pandas: the `data` extra); plot with frame.plot(x="sim_time_s", y="x1/error_m")
try:
    frame = asmcu.to_pandas()
    print(frame[["x1/error_m", "x1/force_cmd_N", "x1/current_A"]].describe().loc[["mean", "std", "min", "max"]])
except ImportError as exc:
    print(exc)

# %% Sweep the carriages' mass: five plants stepped together in one batch
base = twin.config(controller="asmcu")
factors = np.linspace(0.8, 1.2, 5)
sweep = twin.simulate_many(twin.variants(base, carriage_mass=factors))
print("carriage mass   max|e| x1 [um]   energy [J]")
for factor, r in zip(factors, sweep):
    print(f"{factor:13.2f}   {r.metric('max_abs_error_m', 'x1') * 1e6:14.3f}   {r.metric('energy_electrical_J'):10.3f}")
