"""Compiled controller laws the simulator can run inside its compiled loop.

A controller offers ``kernel() -> (code, memory, parameters)`` with ``code`` one of
`KERNEL_CODES`, plus `REFERENCE` when a reference model (`rovlab.control.reference_model`) runs in
front of the law: its memory and parameters then come first.  The loop dispatches on the integer
instead of taking the step function as a first-class argument: numba cannot cache a function
whose signature holds a dispatcher type, so that design recompiled the whole loop (about 7 s) in
every new process.

`controller_batch_step` runs the same laws for a batch of vehicles (`rovlab.sim.batch`): each
lane's columns go through the scalar law, so a vehicle in a batch is controlled bit for bit as it
is alone.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rovlab.control.open_loop import open_loop_kernel_step
from rovlab.control.pd import pd_kernel_step
from rovlab.control.reference_model import N_MEMORY as REF_MEMORY
from rovlab.control.reference_model import N_PARAMS as REF_PARAMS
from rovlab.control.reference_model import reference_kernel_step

KERNEL_CODES = {"open_loop": 0, "pd": 1}
#: added to a law's code when a reference model runs in front of it
REFERENCE = 100


@njit(cache=True, inline="always")
def _law_step(code, t, y, ref, mem, cpar, out):
    if code == 0:
        open_loop_kernel_step(t, y, ref, mem, cpar, out)
    else:
        pd_kernel_step(t, y, ref, mem, cpar, out)


@njit(cache=True, inline="always")
def controller_kernel_step(code, t, y, ref, mem, cpar, out):
    """Run compiled law ``code`` (see `KERNEL_CODES`, `REFERENCE`) for one sample."""
    if code >= REFERENCE:
        r = np.empty(12)
        reference_kernel_step(y, ref, mem[:REF_MEMORY], cpar[:REF_PARAMS], r)
        _law_step(code - REFERENCE, t, y, r, mem[REF_MEMORY:], cpar[REF_PARAMS:], out)
    else:
        _law_step(code, t, y, ref, mem, cpar, out)


@njit(cache=True, inline="always")
def controller_batch_step(code, t, Y, REF, MEM, CPAR, OUT, col):
    """`controller_kernel_step` for every lane: Y, REF (12, L), MEM (nm, L), CPAR (np, L), OUT
    (nu, L); ``col`` is scratch of at least 24 + nm + np + nu floats."""
    L = Y.shape[1]
    nm, npar, nu = MEM.shape[0], CPAR.shape[0], OUT.shape[0]
    y = col[0:12]
    r = col[12:24]
    m = col[24:24 + nm]
    p = col[24 + nm:24 + nm + npar]
    o = col[24 + nm + npar:24 + nm + npar + nu]
    for b in range(L):
        for i in range(12):
            y[i] = Y[i, b]
            r[i] = REF[i, b]
        for i in range(nm):
            m[i] = MEM[i, b]
        for i in range(npar):
            p[i] = CPAR[i, b]
        controller_kernel_step(code, t, y, r, m, p, o)
        for i in range(nm):
            MEM[i, b] = m[i]
        for i in range(nu):
            OUT[i, b] = o[i]
