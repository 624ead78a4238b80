"""Integrators of the region system on one stepper base (``base.Stepper``, ``batch_base.BatchStepper``): the exact
piecewise-linear stepper, the paper's Hénon RK4 and the compiled batch, chosen by name with
:func:`make_stepper` / :func:`make_batch`."""

from flutter_ros.integrate.methods import METHODS, Method, make_batch, make_stepper

__all__ = ["METHODS", "Method", "make_batch", "make_stepper"]
