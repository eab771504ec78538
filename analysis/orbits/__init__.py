"""Periodic orbits of the engine-driven piston: shooting, continuation, bifurcations, basins (docs/orbits.md)."""
