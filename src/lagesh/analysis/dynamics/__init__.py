"""Motion over time: linear and nonlinear simulation, limit cycles and bifurcation sweeps."""
