"""The 6-DOF vehicle model of `rovlab.model.kernel` for a batch of vehicles at once (lanes).

One lane is one vehicle with its own parameters; a chunk of ``L`` lanes is stored
structure-of-arrays, every quantity a row of ``L`` numbers (state ``X[i, b]``, mass matrix
``M[i, j, b]``, thruster matrix ``T[i, j, b]``).  Each formula of `rovlab.model.kernel.vehicle_rhs`
is written once as a loop over the lanes, in the same order of operations, so that

* the compiler turns every lane loop into SIMD instructions (the sines and cosines, which it
  cannot, are taken first in loops of their own), which is what makes a batch of vehicles several
  times faster per vehicle than one vehicle at a time, and
* lane ``b`` computes bit for bit what the scalar kernel computes for vehicle ``b``: no
  reassociation is allowed (numba compiles without fast-math), so a batched run equals the
  single runs of `rovlab.sim.simulate` (tested).

The thruster model (static, first order, DC motor) is one for the whole batch: it sets the number
of states.  Everything else is per lane, including whether the tether fit acts.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from rovlab.model.thrusters import dc_motor_steady_voltage


class BatchParams(NamedTuple):
    """`rovlab.model.kernel.KernelParams` of ``C`` chunks of ``L`` vehicles, lanes last.

    Every array has the chunk first and the lane last: ``M`` is (C, 6, 6, L), ``W`` is (C, L),
    ``T`` is (C, 6, n, L), ``tp`` is (C, n, 11, L); ``model`` is the batch's thruster model
    code and ``tether_on`` (C, L) is 1.0 where the lane's tether fit acts.
    """

    M: np.ndarray
    Minv: np.ndarray
    W: np.ndarray
    B: np.ndarray
    r_G: np.ndarray
    r_B: np.ndarray
    Dl: np.ndarray
    Dq: np.ndarray
    T: np.ndarray
    f_max: np.ndarray
    f_min: np.ndarray
    model: int
    tp: np.ndarray
    tether_on: np.ndarray
    tC: np.ndarray
    tDx: np.ndarray
    tDy: np.ndarray
    r_att: np.ndarray


class ChunkParams(NamedTuple):
    """One chunk of `BatchParams` (every array without its chunk axis)."""

    M: np.ndarray
    Minv: np.ndarray
    W: np.ndarray
    B: np.ndarray
    r_G: np.ndarray
    r_B: np.ndarray
    Dl: np.ndarray
    Dq: np.ndarray
    T: np.ndarray
    f_max: np.ndarray
    f_min: np.ndarray
    model: int
    tp: np.ndarray
    tether_on: np.ndarray
    tC: np.ndarray
    tDx: np.ndarray
    tDy: np.ndarray
    r_att: np.ndarray


_LANE_FIELDS = ("M", "Minv", "W", "B", "r_G", "r_B", "Dl", "Dq", "T", "f_max", "f_min", "tp", "tC", "tDx",
                "tDy", "r_att")


def batch_params(params: list, lanes: int) -> BatchParams:
    """Stack the `KernelParams` of the vehicles into chunks of ``lanes`` lanes.

    The last chunk is padded with copies of the last vehicle (their lanes are computed and
    discarded).  All vehicles must share the thruster model and the number of thrusters.
    """
    from rovlab.errors import InputError

    B = len(params)
    if B == 0:
        raise InputError("batch: no vehicles")
    model = params[0].model
    n = params[0].T.shape[1]
    for k, p in enumerate(params):
        if p.model != model or p.T.shape[1] != n:
            from rovlab.model.thrusters import MODEL_CODES

            name = {code: m for m, code in MODEL_CODES.items()}
            raise InputError(f"batch: vehicle {k} has {p.T.shape[1]} thrusters of thruster model "
                             f"{name.get(int(p.model), p.model)!r}, vehicle 0 {n} of {name.get(int(model), model)!r}: "
                             "a batch shares the thruster model and the number of thrusters (they set the state); "
                             "run such vehicles in separate batches")
    C = -(-B // lanes)
    idx = np.minimum(np.arange(C * lanes), B - 1)
    out = {}
    for f in _LANE_FIELDS:
        a = np.stack([np.asarray(getattr(params[i], f), float) for i in idx])      # (C L, ...)
        a = a.reshape((C, lanes) + a.shape[1:])
        out[f] = np.ascontiguousarray(np.moveaxis(a, 1, -1))                     # (C, ..., L)
    out["W"] = np.ascontiguousarray(np.array([params[i].W for i in idx], float).reshape(C, lanes))
    out["B"] = np.ascontiguousarray(np.array([params[i].B for i in idx], float).reshape(C, lanes))
    tether = np.array([float(params[i].tether_on) for i in idx]).reshape(C, lanes)
    return BatchParams(model=int(model), tether_on=np.ascontiguousarray(tether), **out)


@njit(cache=True, inline="always")
def chunk(P, c):
    """The `ChunkParams` of chunk ``c``."""
    return ChunkParams(P.M[c], P.Minv[c], P.W[c], P.B[c], P.r_G[c], P.r_B[c], P.Dl[c], P.Dq[c], P.T[c],
                       P.f_max[c], P.f_min[c], P.model, P.tp[c], P.tether_on[c], P.tC[c], P.tDx[c], P.tDy[c],
                       P.r_att[c])


#: rows of the scratch array of `batch_rhs`, per lane; with n thrusters add 3 n
RHS_ROWS = 60


@njit(cache=True, inline="always")
def batch_saturate(cmd, p, out, nsat):
    """`rovlab.model.kernel.saturate` per lane: clip (n, L) demands into ``out``, count the clipped
    thrusters of each lane into ``nsat`` (L,) (added)."""
    n, L = cmd.shape
    for i in range(n):
        for b in range(L):
            c = cmd[i, b]
            if c > p.f_max[i, b]:
                c = p.f_max[i, b]
                nsat[b] += 1.0
            elif c < p.f_min[i, b]:
                c = p.f_min[i, b]
                nsat[b] += 1.0
            out[i, b] = c


@njit(cache=True, inline="always")
def _clip_into(cmd, p, out):
    n, L = cmd.shape
    for i in range(n):
        for b in range(L):
            c = cmd[i, b]
            if c > p.f_max[i, b]:
                c = p.f_max[i, b]
            elif c < p.f_min[i, b]:
                c = p.f_min[i, b]
            out[i, b] = c


@njit(cache=True, inline="always")
def batch_rhs(x, cmd, d, p, xdot, w):
    """f(x, u, d) of every lane (`rovlab.model.kernel.vehicle_rhs`, the same arithmetic).

    x, xdot : (nx, L); cmd : (n, L) thrust demands; d : (11, L) disturbances; p : ChunkParams;
    w : (RHS_ROWS + 3 n, L) scratch.
    """
    n, L = cmd.shape
    cphi, sphi, cth, sth, cpsi, spsi = w[0], w[1], w[2], w[3], w[4], w[5]
    for b in range(L):
        cphi[b] = np.cos(x[9, b])
        sphi[b] = np.sin(x[9, b])
    for b in range(L):
        cth[b] = np.cos(x[10, b])
        sth[b] = np.sin(x[10, b])
    for b in range(L):
        cpsi[b] = np.cos(x[11, b])
        spsi[b] = np.sin(x[11, b])
    R = w[6:15]
    Tt = w[15:24]
    for b in range(L):
        R[0, b] = cpsi[b] * cth[b]
        R[1, b] = -spsi[b] * cphi[b] + cpsi[b] * sth[b] * sphi[b]
        R[2, b] = spsi[b] * sphi[b] + cpsi[b] * cphi[b] * sth[b]
        R[3, b] = spsi[b] * cth[b]
        R[4, b] = cpsi[b] * cphi[b] + sphi[b] * sth[b] * spsi[b]
        R[5, b] = -cpsi[b] * sphi[b] + sth[b] * spsi[b] * cphi[b]
        R[6, b] = -sth[b]
        R[7, b] = cth[b] * sphi[b]
        R[8, b] = cth[b] * cphi[b]
        tth = sth[b] / cth[b]
        Tt[0, b] = 1.0
        Tt[1, b] = sphi[b] * tth
        Tt[2, b] = cphi[b] * tth
        Tt[3, b] = 0.0
        Tt[4, b] = cphi[b]
        Tt[5, b] = -sphi[b]
        Tt[6, b] = 0.0
        Tt[7, b] = sphi[b] / cth[b]
        Tt[8, b] = cphi[b] / cth[b]
    nur = w[24:30]
    dvc = w[30:33]
    for b in range(L):
        vc0 = R[0, b] * d[0, b] + R[3, b] * d[1, b] + R[6, b] * d[2, b]
        vc1 = R[1, b] * d[0, b] + R[4, b] * d[1, b] + R[7, b] * d[2, b]
        vc2 = R[2, b] * d[0, b] + R[5, b] * d[1, b] + R[8, b] * d[2, b]
        nur[0, b] = x[0, b] - vc0
        nur[1, b] = x[1, b] - vc1
        nur[2, b] = x[2, b] - vc2
        nur[3, b] = x[3, b]
        nur[4, b] = x[4, b]
        nur[5, b] = x[5, b]
        dvc[0, b] = -(x[4, b] * vc2 - x[5, b] * vc1)
        dvc[1, b] = -(x[5, b] * vc0 - x[3, b] * vc2)
        dvc[2, b] = -(x[3, b] * vc1 - x[4, b] * vc0)

    # thrusters
    f = w[RHS_ROWS:RHS_ROWS + n]
    dact = w[RHS_ROWS + n:RHS_ROWS + 2 * n]
    csat = w[RHS_ROWS + 2 * n:RHS_ROWS + 3 * n]
    _clip_into(cmd, p, csat)
    if p.model == 0:
        for i in range(n):
            for b in range(L):
                f[i, b] = csat[i, b]
    elif p.model == 1:
        for i in range(n):
            for b in range(L):
                f[i, b] = x[12 + i, b]
                dact[i, b] = (p.tp[i, 1, b] * csat[i, b] - x[12 + i, b]) / p.tp[i, 0, b]
    else:
        for i in range(n):
            for b in range(L):
                tp = p.tp[i]
                V = dc_motor_steady_voltage(csat[i, b], tp[2, b], tp[3, b], tp[4, b], tp[5, b], tp[6, b],
                                            tp[7, b], tp[8, b], tp[9, b])
                Vmax = tp[10, b]
                V = min(max(V, -Vmax), Vmax)
                om = x[12 + i, b]
                if om >= 0.0:
                    f[i, b] = tp[6, b] * om * om
                    q = tp[8, b] * om * om
                else:
                    f[i, b] = -tp[7, b] * om * om
                    q = -tp[9, b] * om * om
                K_m, R_m = tp[3, b], tp[4, b]
                dact[i, b] = ((K_m / R_m) * V - (tp[5, b] + K_m * K_m / R_m) * om - q) / tp[2, b]

    rhs = w[33:39]
    for i in range(6):
        for b in range(L):
            rhs[i, b] = d[5 + i, b]
        for j in range(n):
            for b in range(L):
                rhs[i, b] += p.T[i, j, b] * f[j, b]
    _tether(x, d, p, R, rhs, L)

    # C(nu_r) nu_r (rovlab.model.coriolis.coriolis_vector)
    a = w[39:45]
    for i in range(6):
        for b in range(L):
            a[i, b] = 0.0
        for j in range(6):
            for b in range(L):
                a[i, b] += p.M[i, j, b] * nur[j, b]
    cv = w[45:51]
    for b in range(L):
        v0, v1, v2 = nur[0, b], nur[1, b], nur[2, b]
        w0, w1, w2 = nur[3, b], nur[4, b], nur[5, b]
        a10, a11, a12, a20, a21, a22 = a[0, b], a[1, b], a[2, b], a[3, b], a[4, b], a[5, b]
        cv[0, b] = w1 * a12 - w2 * a11
        cv[1, b] = w2 * a10 - w0 * a12
        cv[2, b] = w0 * a11 - w1 * a10
        cv[3, b] = v1 * a12 - v2 * a11 + w1 * a22 - w2 * a21
        cv[4, b] = v2 * a10 - v0 * a12 + w2 * a20 - w0 * a22
        cv[5, b] = v0 * a11 - v1 * a10 + w0 * a21 - w1 * a20
    # g(eta) (rovlab.model.restoring.gvect_trig)
    g = w[51:57]
    for b in range(L):
        W, Bu = p.W[b], p.B[b]
        rG, rB = p.r_G, p.r_B
        g[0, b] = (W - Bu) * sth[b]
        g[1, b] = -(W - Bu) * cth[b] * sphi[b]
        g[2, b] = -(W - Bu) * cth[b] * cphi[b]
        g[3, b] = (-(rG[1, b] * W - rB[1, b] * Bu) * cth[b] * cphi[b]
                   + (rG[2, b] * W - rB[2, b] * Bu) * cth[b] * sphi[b])
        g[4, b] = (rG[2, b] * W - rB[2, b] * Bu) * sth[b] + (rG[0, b] * W - rB[0, b] * Bu) * cth[b] * cphi[b]
        g[5, b] = (-(rG[0, b] * W - rB[0, b] * Bu) * cth[b] * sphi[b]
                   - (rG[1, b] * W - rB[1, b] * Bu) * sth[b])
    for i in range(6):
        for b in range(L):
            rhs[i, b] -= cv[i, b] + (p.Dl[i, b] + p.Dq[i, b] * abs(nur[i, b])) * nur[i, b] + g[i, b]
    for i in range(6):
        for b in range(L):
            xdot[i, b] = 0.0
        for j in range(6):
            for b in range(L):
                xdot[i, b] += p.Minv[i, j, b] * rhs[j, b]
    for i in range(3):
        for b in range(L):
            xdot[i, b] += dvc[i, b]
    for i in range(3):
        for b in range(L):
            xdot[6 + i, b] = R[3 * i, b] * x[0, b] + R[3 * i + 1, b] * x[1, b] + R[3 * i + 2, b] * x[2, b]
            xdot[9 + i, b] = Tt[3 * i, b] * x[3, b] + Tt[3 * i + 1, b] * x[4, b] + Tt[3 * i + 2, b] * x[5, b]
    for i in range(x.shape[0] - 12):
        for b in range(L):
            xdot[12 + i, b] = dact[i, b]


@njit(cache=True, inline="always")
def _cubic(D, k, a, b):
    return a * (D[k, 0, b] + a * (D[k, 1, b] + a * D[k, 2, b]))


@njit(cache=True, inline="always")
def _tether(x, d, p, R, out, L):
    """`rovlab.model.kernel.tether_wrench_body` in the lanes whose tether fit acts."""
    for b in range(L):
        if p.tether_on[b] != 1.0:
            continue
        rx = d[3, b] - x[6, b]
        ry = d[4, b] - x[7, b]
        ax, ay = abs(rx), abs(ry)
        sx = -1.0 if rx < 0.0 else 1.0
        sy = -1.0 if ry < 0.0 else 1.0
        F0 = p.tC[0, b] + sx * _cubic(p.tDx, 0, ax, b) + _cubic(p.tDy, 0, ay, b)
        F1 = p.tC[1, b] + _cubic(p.tDx, 1, ax, b) + sy * _cubic(p.tDy, 1, ay, b)
        F2 = p.tC[2, b] + _cubic(p.tDx, 2, ax, b) + _cubic(p.tDy, 2, ay, b)
        f0 = R[0, b] * F0 + R[3, b] * F1 + R[6, b] * F2
        f1 = R[1, b] * F0 + R[4, b] * F1 + R[7, b] * F2
        f2 = R[2, b] * F0 + R[5, b] * F1 + R[8, b] * F2
        r = p.r_att
        out[0, b] += f0
        out[1, b] += f1
        out[2, b] += f2
        out[3, b] += r[1, b] * f2 - r[2, b] * f1
        out[4, b] += r[2, b] * f0 - r[0, b] * f2
        out[5, b] += r[0, b] * f1 - r[1, b] * f0


@njit(cache=True, inline="always")
def batch_rk4(x, cmd, d, p, h, K, xt, w, xnew):
    """`rovlab.model.kernel.rk4_step` for every lane: K (4, nx, L), xt (nx, L) and w (`batch_rhs`)
    scratch, xnew (nx, L) out (may not alias x)."""
    m, L = x.shape
    for st in range(4):
        if st == 0:
            for i in range(m):
                for b in range(L):
                    xt[i, b] = x[i, b]
        else:
            c = h if st == 3 else 0.5 * h
            for i in range(m):
                for b in range(L):
                    xt[i, b] = x[i, b] + c * K[st - 1, i, b]
        batch_rhs(xt, cmd, d, p, K[st], w)
    for i in range(m):
        for b in range(L):
            xnew[i, b] = x[i, b] + h / 6.0 * (K[0, i, b] + 2.0 * K[1, i, b] + 2.0 * K[2, i, b] + K[3, i, b])
