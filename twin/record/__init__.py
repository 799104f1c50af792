"""Sinks and recorders: Rerun and MCAP, rendered frames and the 3D scene, the options of a run's
recording, the recorders of a run (in this process for live viewing, else in a writer process).

Imports the simulation layers below it; only a run that records imports Rerun or Foxglove."""
