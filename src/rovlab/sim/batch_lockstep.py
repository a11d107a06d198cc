"""The batched loop for a numpy-batched law (`rovlab.control.batched`): the constrained MPC.

`rovlab.sim.batch.simulate_batch` runs a compiled law inside its compiled loop.  A law whose QP
is solved in Python cannot run there; here the loop is in Python, one controller sample of
every vehicle at a time: the measurements of all lanes, one stacked step of the law (the lanes
whose constraints are active solving their own QP), then the compiled model advances every lane
over the sample (`rovlab.sim.batch._advance`, the batch's RK4).  Each lane sees what its own
`simulate` run sees (the same noise stream, references, command held over the sample,
saturation), so its record is that run's (tested).

The cost per sample is a few dozen numpy calls for the whole batch instead of per vehicle:
24 MPCs of paper 000's gain sweep take about as long as two or three alone.
"""

from __future__ import annotations

import numba
import numpy as np

from rovlab.model.kernel import D_SIZE
from rovlab.sim.simulate import BOUNDS, recorded_steps

__all__ = ["run_lockstep"]


def _vehicle_major(A, B):
    """(C, k, L) -> (B, k)."""
    C, k, L = A.shape
    return A.transpose(0, 2, 1).reshape(C * L, k)[:B]


def _lane_major(U, C, L):
    """(B, k) -> (C, k, L), the padded lanes repeating the last vehicle."""
    B, k = U.shape
    if B < C * L:
        U = U[np.minimum(np.arange(C * L), B - 1)]
    return np.ascontiguousarray(U.reshape(C, L, k).transpose(0, 2, 1))


def run_lockstep(law, vehicles, controllers, scenarios, P, SC, X, tpinv, allocators, nuc, k_rec, L, progress):
    """Simulate the batch with the numpy-batched ``law``; returns the `BatchResult`.

    ``P``, ``SC``, ``X``: the batch's parameters, scenario table and initial states in lanes
    (`rovlab.sim.batch`); ``tpinv`` (B, n, 6) each vehicle's pseudo-inverse (zeros for a
    thrust-commanding lane); ``allocators`` (B,) the allocation of each lane that commands
    generalised forces (None for a thrust-commanding lane): the pseudo-inverse, or the bounded
    least-squares QP solved for that lane each sample as `simulate` solves it.
    """
    from rovlab.sim.batch import _assemble

    B = len(vehicles)
    sc0, v0 = scenarios[0], vehicles[0]
    nx, n = v0.n_states, v0.n_thrusters
    ns, nsub = sc0.n_samples, sc0.substeps
    rec = recorded_steps(sc0.n_steps, k_rec)
    rec_samples = np.unique(np.minimum(rec // nsub, ns - 1))
    out = {"X": np.full((B, rec.size, nx), np.nan), "CMD": np.empty((B, rec_samples.size, n)),
           "UC": np.empty((B, rec_samples.size, nuc)), "REF": np.empty((B, rec_samples.size, 12)),
           "DIS": np.empty((B, rec_samples.size, D_SIZE)), "NSAT": np.zeros(B, np.int64),
           "FIRST": np.full(B, -1, np.int64), "STATUS": np.zeros((X.shape[0], L), np.int64),
           "LIMITED": np.zeros(B, np.int64)}
    tau_lane = [a is not None for a in allocators]
    out["X"][:, 0] = _vehicle_major(X, B)
    law.reset()
    # one sample of a small batch is cheaper than waking the other threads for it (about 0.1 ms
    # here, measured: 24 MPCs 0.25 s on one thread, 0.47 s on two): parallel only with at least
    # two chunks per thread
    threads = numba.get_num_threads()
    numba.set_num_threads(threads if X.shape[0] >= 2 * threads else 1)
    try:
        _loop(law, vehicles, scenarios, X, P, SC, out, rec, rec_samples, allocators, np.stack(tpinv), progress)
    finally:
        numba.set_num_threads(threads)
    return _assemble(vehicles, controllers, scenarios, rec, rec_samples, out["X"], out["CMD"], out["UC"], out["REF"],
                     out["DIS"], out["NSAT"], out["FIRST"], out["STATUS"].reshape(-1)[:B], L, tau_lane, k_rec,
                     infeasible=law.infeasible_counts(), limited=out["LIMITED"] if any(tau_lane) else None,
                     allocators=allocators)


def _loop(law, vehicles, scenarios, X, P, SC, out, rec, rec_samples, allocators, T, progress):
    """Every sample of the run into ``out``, a block of `rovlab.sim.batch.BLOCK_STEPS` steps at a
    time (noise, references and disturbances drawn per block, as `simulate` draws them)."""
    from rovlab.sim.batch import BLOCK_STEPS, CONTROLLER_OUTPUT, _advance

    B = len(vehicles)
    C, nx, L = X.shape
    n = vehicles[0].n_thrusters
    sc0 = scenarios[0]
    ns, nsub, h, cdt = sc0.n_samples, sc0.substeps, sc0.dt, sc0.controller_dt
    XR, CMDR, UCR, REFR, DISR = out["X"], out["CMD"], out["UC"], out["REF"], out["DIS"]
    NSAT, FIRST, STATUS, LIMITED = out["NSAT"], out["FIRST"], out["STATUS"], out["LIMITED"]
    tau_all = all(a is not None for a in allocators)
    qp = [b for b, a in enumerate(allocators) if a is not None and a.method == "qp"]
    status = STATUS.reshape(-1)
    f_min = np.stack([np.asarray(v.params.f_min, float) for v in vehicles])
    f_max = np.stack([np.asarray(v.params.f_max, float) for v in vehicles])
    x0s = [sc.initial_state(nx) for sc in scenarios]
    scratch = np.zeros((C, L), np.int64)
    # the commands reach _advance as thrust demands (mapped here, as `simulate` maps them)
    no_tau = np.zeros((C, L), bool)
    T0 = np.zeros((C, n, 6, L))
    # a sample with a recorded step inside it is integrated one step at a time
    inside = np.zeros(ns, bool)
    inside[np.minimum(rec[rec % nsub != 0] // nsub, ns - 1)] = True
    mb = max(1, min(ns, BLOCK_STEPS // nsub))
    gens = [sc.noise_blocks(mb) for sc in scenarios]
    j = 1                                 # the next recorded step to fill (step 0: the initial state)
    q = 0                                 # the next recorded sample
    for a in range(0, ns, mb):
        m = min(mb, ns - a)
        refs = np.stack([sc.references(x0, a, a + m) for sc, x0 in zip(scenarios, x0s)])      # (B, m, 12)
        dists = np.stack([sc.disturbances(a, a + m) for sc in scenarios])                      # (B, m, D)
        noise = np.stack([next(g) for g in gens])                                              # (B, m, 12)
        for s in range(m):
            sg = a + s
            dead = status[:B] != 0
            Y = _vehicle_major(X[:, :12], B) + noise[:, s]
            if dead.any():
                Y[dead] = 0.0             # a diverged lane's law is fed rest (its record has ended)
            U = np.asarray(law.step(sg * nsub * h, Y, refs[:, s]), float)
            bad = ~np.isfinite(U).all(axis=1) & ~dead
            if bad.any():
                status[np.flatnonzero(bad)] = sg * nsub * 1000 + CONTROLLER_OUTPUT
                U = np.where(np.isfinite(U), U, 0.0)
            # the lanes command one kind (`simulate_batch` checks): all generalised forces or all thrust
            CMD = (T @ U[:, :, None])[..., 0] if tau_all else U
            for b in qp:
                # the lane's bounded least squares; its fast path returns the pseudo-inverse itself,
                # anything else met a limit (as `simulate` counts it)
                f = allocators[b].allocate(U[b, :6])
                LIMITED[b] += int(not np.array_equal(f, CMD[b]))
                CMD[b] = f
            sat = ((CMD > f_max) | (CMD < f_min)).any(axis=1)
            NSAT += sat
            FIRST[(FIRST < 0) & sat] = sg
            if q < rec_samples.size and rec_samples[q] == sg:
                CMDR[:, q] = CMD
                UCR[:, q, :U.shape[1]] = U
                REFR[:, q] = refs[:, s]
                DISR[:, q] = dists[:, s]
                q += 1
            Ul = _lane_major(CMD, C, L)
            for k0, steps in ([(sg * nsub + i, 1) for i in range(nsub)] if inside[sg] else [(sg * nsub, nsub)]):
                _advance(X, P, SC, Ul, T0, no_tau, sg, k0, steps, h, cdt, BOUNDS, STATUS, scratch)
                if j < rec.size and rec[j] == k0 + steps:
                    XR[:, j] = _vehicle_major(X, B)
                    j += 1
        if progress:
            progress((a + m) / ns)
