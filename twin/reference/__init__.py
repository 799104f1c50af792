"""What the axes are asked to do: trajectories (named and CSV, with feasibility and travel checks),
the paper's scenarios, the open loop's current profiles (excitation) and contour geometry.

Imports twin.plant (axis names, limits); nothing above it."""
