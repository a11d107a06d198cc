"""Compiled controller laws the simulator can run inside its compiled loop.

A controller offers ``kernel() -> (code, memory, parameters)`` with ``code`` one of
`KERNEL_CODES`, plus `REFERENCE` when a reference model (`rovlab.control.reference_model`) runs in
front of the law: its memory and parameters then come first.  The loop dispatches on the integer
instead of taking the step function as a first-class argument: numba cannot cache a function
whose signature holds a dispatcher type, so that design recompiled the whole loop (about 7 s) in
every new process.

`controller_batch_step` runs the same laws for a batch of vehicles (`rovlab.sim.batch`): each
lane goes through the scalar law on its own memory and parameters (each lane its own: a batch
may mix laws), so a vehicle in a batch is controlled bit for bit as it is alone.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rovlab.kinematics import fill_rzyx

from rovlab.control.fuzzy import fuzzy_kernel_step
from rovlab.control.lti_controller import lti_kernel_step
from rovlab.control.open_loop import open_loop_kernel_step
from rovlab.control.pd import pd_kernel_step
from rovlab.control.pid import pid_kernel_step
from rovlab.control.reference_model import N_MEMORY as REF_MEMORY
from rovlab.control.reference_model import N_PARAMS as REF_PARAMS
from rovlab.control.reference_model import reference_kernel_step
from rovlab.control.sliding_mode import smc_kernel_step

#: laws on the whole pose (0, 1) and channel laws on the body-frame errors of the vehicle's
#: controlled DOFs (2: `rovlab.control.vehicle_channels.BodyFrameChannels` around one of
#: `CHANNEL_LAWS`)
KERNEL_CODES = {"open_loop": 0, "pd": 1, "channels": 2}
#: added to a law's code when a reference model runs in front of it
REFERENCE = 100
#: the channel laws: per-channel PID (also the P and PD loops of the cascades), sliding mode,
#: fuzzy PD, an LTI controller (H-infinity, LQG/LTR; with the scaling compensators), and a
#: cascade of an outer law around an inner one (`rovlab.control.cascade.Cascade`)
CHANNEL_LAWS = {"pid": 1, "smc": 2, "fuzzy": 3, "lti": 4, "cascade": 5}
#: header of a channel program: n channels, thrust output, n outputs, the channels' DOF indices
#: (6 slots), the law's kind and its parameter and memory sizes
_HEAD = 12
#: header of a cascade: outer kind, parameter and memory sizes; the same of the inner law; a
#: flag for direct channels
_CASCADE_HEAD = 7


@njit(cache=True)
def _simple_law(kind, t, y, r, ydot, mem, cpar, out):
    if kind == 1:
        pid_kernel_step(t, y, r, ydot, mem, cpar, out)
    elif kind == 2:
        smc_kernel_step(t, y, r, ydot, mem, cpar, out)
    elif kind == 3:
        fuzzy_kernel_step(t, y, r, ydot, mem, cpar, out)
    else:
        lti_kernel_step(t, y, r, ydot, mem, cpar, out)


@njit(cache=True)
def _cascade(t, y, r, ydot, mem, cpar, out):
    """`rovlab.control.cascade.Cascade.step` (no to_inner map: the body-frame errors already are
    in the frame of the velocities): v = outer(y, r, ydot); on direct channels the inner loop sees
    y - r with reference 0; u = inner(ydot, v)."""
    n = y.shape[0]
    ko, npo, nmo = int(cpar[0]), int(cpar[1]), int(cpar[2])
    ki, npi, nmi = int(cpar[3]), int(cpar[4]), int(cpar[5])
    direct = cpar[6] > 0.5
    dmask = cpar[_CASCADE_HEAD:_CASCADE_HEAD + n]
    po = _CASCADE_HEAD + n
    v = np.empty(n)
    yi = np.empty(n)
    _simple_law(ko, t, y, r, ydot, mem[0:nmo], cpar[po:po + npo], v)
    for i in range(n):
        yi[i] = ydot[i]
        if direct and dmask[i] > 0.5:
            yi[i] = y[i] - r[i]
            v[i] = 0.0
    _simple_law(ki, t, yi, v, yi, mem[nmo:nmo + nmi], cpar[po + npo:po + npo + npi], out)


@njit(cache=True)
def _channels(t, y, ref, mem, cpar, out):
    """`rovlab.control.vehicle_channels.BodyFrameChannels.step`: the law of the program in
    ``cpar`` on the channels' body-frame pose errors and velocity errors, its output as thrust
    demands or as the generalised forces of the channels (the others zero)."""
    n = int(cpar[0])
    thrust = cpar[1] > 0.5
    nout = int(cpar[2])
    kind = int(cpar[9])
    npar = int(cpar[10])
    # J(eta)^-1 (eta_ref - eta), the heading error wrapped (rovlab.kinematics.body_pose_error;
    # the angle part in closed form where the Python path solves with LAPACK)
    e = np.empty(6)
    for i in range(6):
        e[i] = ref[6 + i] - y[6 + i]
    e[5] = (e[5] + np.pi) % (2 * np.pi) - np.pi
    cph, sph = np.cos(y[9]), np.sin(y[9])
    cth, sth = np.cos(y[10]), np.sin(y[10])
    cps, sps = np.cos(y[11]), np.sin(y[11])
    R = np.empty((3, 3))
    fill_rzyx(cph, sph, cth, sth, cps, sps, R)
    eb = np.empty(6)
    for i in range(3):
        eb[i] = R[0, i] * e[0] + R[1, i] * e[1] + R[2, i] * e[2]
    eb[3] = e[3] - sth * e[5]
    eb[4] = cph * e[4] + cth * sph * e[5]
    eb[5] = -sph * e[4] + cth * cph * e[5]
    z = np.zeros(n)
    r = np.empty(n)
    rate = np.empty(n)
    for k in range(n):
        i = int(cpar[3 + k])
        r[k] = eb[i]
        rate[k] = y[i] - ref[i]
    u = np.empty(nout)
    law = cpar[_HEAD:_HEAD + npar]
    if kind == 5:
        _cascade(t, z, r, rate, mem, law, u)
    else:
        _simple_law(kind, t, z, r, rate, mem, law, u)
    if thrust:
        for i in range(nout):
            out[i] = u[i]
    else:
        for i in range(6):
            out[i] = 0.0
        for k in range(n):
            out[int(cpar[3 + k])] = u[k]


@njit(cache=True, inline="always")
def _law_step(code, t, y, ref, mem, cpar, out):
    if code == 0:
        open_loop_kernel_step(t, y, ref, mem, cpar, out)
    elif code == 1:
        pd_kernel_step(t, y, ref, mem, cpar, out)
    else:
        _channels(t, y, ref, mem, cpar, out)


@njit(cache=True, inline="always")
def controller_kernel_step(code, t, y, ref, mem, cpar, out):
    """Run compiled law ``code`` (see `KERNEL_CODES`, `REFERENCE`) for one sample."""
    if code >= REFERENCE:
        r = np.empty(12)
        reference_kernel_step(y, ref, mem[:REF_MEMORY], cpar[:REF_PARAMS], r)
        _law_step(code - REFERENCE, t, y, r, mem[REF_MEMORY:], cpar[REF_PARAMS:], out)
    else:
        _law_step(code, t, y, ref, mem, cpar, out)


@njit(cache=True)
def controller_batch_step(codes, t, Y, REF, MEM, CPAR, OUT, col):
    """`controller_kernel_step` for every lane, lane b running law ``codes[b]``: Y, REF (12, L),
    OUT (nu, L); MEM (L, nm) and CPAR (L, np) lane by lane, so that each lane's law works on its
    own memory and parameters in place (an H-infinity law has 681 parameters: copying them into
    a scratch column every step cost more than the law); ``col`` is scratch of at least 24 + nu
    floats."""
    L = Y.shape[1]
    nu = OUT.shape[0]
    y = col[0:12]
    r = col[12:24]
    o = col[24:24 + nu]
    for b in range(L):
        for i in range(12):
            y[i] = Y[i, b]
            r[i] = REF[i, b]
        controller_kernel_step(codes[b], t, y, r, MEM[b], CPAR[b], o)
        for i in range(nu):
            OUT[i, b] = o[i]


# ------------------------------------------------------------------ building the programs
def _law_kernel(law) -> tuple[int, np.ndarray, np.ndarray]:
    """(kind, memory, parameters) of a channel law, or NotImplementedError."""
    from rovlab.control.cascade import Cascade
    from rovlab.control.fuzzy import FuzzyPDController
    from rovlab.control.lti_controller import LTIController
    from rovlab.control.pid import PIDController
    from rovlab.control.sliding_mode import SlidingModeController
    from rovlab.control.vehicle_channels import ScaledInner

    simple = {PIDController: "pid", SlidingModeController: "smc", FuzzyPDController: "fuzzy",
              LTIController: "lti", ScaledInner: "lti"}
    for cls, name in simple.items():
        if type(law) is cls:
            return CHANNEL_LAWS[name], np.asarray(law.kernel_memory(), float), np.asarray(law.kernel_parameters(), float)
    if type(law) is Cascade:
        if law.to_inner is not None or law.to_outer_rate is not None:
            raise NotImplementedError("a cascade with its own to_inner / to_outer_rate map")
        ko, mo, po = _law_kernel(law.outer)
        ki, mi, pi = _law_kernel(law.inner)
        if ko == CHANNEL_LAWS["cascade"] or ki == CHANNEL_LAWS["cascade"]:
            raise NotImplementedError("a cascade inside a cascade")
        n = getattr(law.outer, "n", None)
        if n is None:
            raise NotImplementedError("a cascade whose outer law has no channel count")
        direct = np.zeros(n) if law.direct is None else np.asarray(law.direct, float)
        head = [ko, po.size, mo.size, ki, pi.size, mi.size, float(law.direct is not None)]
        return (CHANNEL_LAWS["cascade"], np.concatenate([mo, mi]),
                np.concatenate([np.asarray(head, float), direct, po, pi]))
    raise NotImplementedError(f"no compiled law for a {type(law).__name__}")


def _law_outputs(kind: int, par: np.ndarray, n: int) -> int:
    """Outputs of a channel law: one per channel, but an LTI law's n_u (thrust demands on a
    thrust plant), and a cascade's inner law's."""
    if kind == CHANNEL_LAWS["lti"]:
        return int(par[1])
    if kind == CHANNEL_LAWS["cascade"]:
        ki, npo = int(par[3]), int(par[1])
        return _law_outputs(ki, par[_CASCADE_HEAD + n + npo:], n)
    return n


def channels_kernel(adapter) -> tuple[int, np.ndarray, np.ndarray]:
    """(code, memory, parameters) of a `BodyFrameChannels` around a compiled channel law.

    Raises
    ------
    NotImplementedError
        The law (or a part of a cascade) has no compiled form.
    """
    kind, mem, par = _law_kernel(adapter.inner)
    idx = np.full(6, -1.0)
    idx[:adapter.channels.n] = adapter.channels.index
    thrust = adapter.output_kind == "thrust"
    n_out = _law_outputs(kind, par, adapter.channels.n) if thrust else adapter.channels.n
    head = np.concatenate([[adapter.channels.n, float(thrust), n_out], idx, [kind, par.size, mem.size]])
    return KERNEL_CODES["channels"], mem, np.concatenate([head, par])


def kernel_of(controller):
    """The controller's ``kernel()`` (code, memory, parameters), or None when it has none or its
    law (a part of it) has no compiled form: the simulator then samples it in Python."""
    k = getattr(controller, "kernel", None)
    if k is None:
        return None
    try:
        return k()
    except NotImplementedError:
        return None
