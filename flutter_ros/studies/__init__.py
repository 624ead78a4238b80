"""Studies built on the model and the integrators: linear flutter, simulation, Lyapunov exponents, sweeps, figures."""
