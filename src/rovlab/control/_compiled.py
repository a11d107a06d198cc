"""Small compiled helpers the controller kernels share (`rovlab.control.kernels`)."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def np_clip(x, lo, hi):
    """``numpy.clip`` of one float: max with ``lo``, then min with ``hi`` (numpy's maximum and
    minimum: the second operand unless the first is strictly larger / smaller, NaN kept), so a
    compiled law clips exactly as its Python twin."""
    if x != x:
        return x
    v = x if x > lo else lo
    return v if v < hi else hi
