"""Running a simulation: a run's configuration and setup (simulation), the parameter file (params),
the closed loop (loop) and its compiled control period (kernel), batches of variants (batch), what a
run records per period (rows: the columns and the Sink interface), metrics and energy (eqs. 27-31).

Imports the plant and the reference; sinks implement rows.Sink and stay above it (twin.record)."""
