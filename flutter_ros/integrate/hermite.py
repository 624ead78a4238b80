"""The start of the crossing search's Newton iteration: the root of the cubic Hermite interpolant of the edge
distance on a bracket, one function for the exact stepper (plain Python) and the compiled kernels (njit)."""

from __future__ import annotations

import math

__all__ = ["hermite_root"]


def hermite_root(h0: float, h1: float, d0: float, d1: float) -> float:
    """Root u in (0, 1) of the cubic Hermite interpolant with p(0) = h0 > 0 > p(1) = h1 and slopes d0, d1 per
    unit u: Newton from the secant point, four iterations, clipped to the bracket (1 if not finite).

    Parameters
    ----------
    h0, h1 : float
        The edge distance at the bracket's ends (h0 > 0 > h1).
    d0, d1 : float
        Its slopes there, per unit of the bracket's length.

    Returns
    -------
    float
        u in [0, 1]: the start of the Newton iteration on the closed form, at low + u·(high − low).
    """
    cubic = 2.0 * h0 + d0 - 2.0 * h1 + d1
    quadratic = -3.0 * h0 - 2.0 * d0 + 3.0 * h1 - d1
    u = h0 / (h0 - h1)
    for _ in range(4):
        slope = (3.0 * cubic * u + 2.0 * quadratic) * u + d0
        if slope == 0.0:
            break
        u = min(1.0, max(0.0, u - (((cubic * u + quadratic) * u + d0) * u + h0) / slope))
    return u if math.isfinite(u) else 1.0
