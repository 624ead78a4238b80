"""Integrators of the region system: the exact piecewise-linear stepper, the paper's Hénon RK4, the batch stepper."""
