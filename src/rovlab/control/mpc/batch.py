"""The Laguerre MPC of B lanes in one set of stacked matrix products (`rovlab.control.batched`).

`LaguerreBatch` is `LaguerreMPC.step` (Wang 2009 ch. 6-8: observer update, unconstrained
optimum ``eta = -Omega^-1 (Psi x^ - Psi_r r)``, constraint check, QP, rate and amplitude clip)
written over a leading lane axis.  The QP, where a lane's unconstrained optimum violates its
constraints, is that lane's own (its DAQP workspace with its warm start, or Hildreth), so a lane
takes exactly the path its single controller would.  `DecentralizedBatch` is
`DecentralizedMPC.step`: the scaling compensators around the block MPCs.
"""

from __future__ import annotations

import numpy as np

from rovlab.control.batched import mv
from rovlab.control.mpc.laguerre_mpc import apply_bounds

__all__ = ["LaguerreBatch", "DecentralizedBatch", "laguerre_key", "decentralized_key"]


def laguerre_key(c) -> tuple:
    """What must agree for LaguerreMPCs to stack: the sizes, the QP and the bound kinds."""
    return ("laguerre", c.n_x, c.n_y, c.n_u, c.Omega.shape[0], c._nc, c.qp, c._has_rate, c._has_amp, float(c.dt))


def decentralized_key(c) -> tuple:
    """What must agree for DecentralizedMPCs to stack: the block layout (the block MPCs may
    differ: `LaguerreBatch` groups them)."""
    return ("decentralized", tuple(map(tuple, c._in)), tuple(map(tuple, c._out)), c.pre.shape, c.post.shape,
            tuple(m.n_u for m in c.mpcs))


def _stacked(mpcs, name):
    return np.ascontiguousarray(np.stack([np.asarray(getattr(m, name), float) for m in mpcs]))


class LaguerreBatch:
    """`LaguerreMPC` controllers stepped together: those of one `laguerre_key` as one stack
    (`_LaguerreStack`), the stacks side by side (lanes of an N = 2 MPC beside N = 8 ones)."""

    def __init__(self, mpcs):
        self.mpcs = list(mpcs)
        groups: dict = {}
        for r, m in enumerate(self.mpcs):
            groups.setdefault(laguerre_key(m), []).append(r)
        self._groups = [(np.array(rows), _LaguerreStack([self.mpcs[r] for r in rows])) for rows in groups.values()]
        self.n_u = self.mpcs[0].n_u
        if any(m.n_u != self.n_u for m in self.mpcs):
            raise ValueError("LaguerreBatch: MPCs with different numbers of inputs")
        self.n_out = self.n_u

    def reset(self) -> None:
        for _, g in self._groups:
            g.reset()

    def infeasible_counts(self) -> np.ndarray:
        out = np.zeros(len(self.mpcs), np.int64)
        for rows, g in self._groups:
            out[rows] = g.infeasible
        return out

    def step(self, t, Y, R) -> np.ndarray:
        """`LaguerreMPC.step` of every row: Y, R (rows, q) -> u (rows, m)."""
        if len(self._groups) == 1:
            return self._groups[0][1].step(Y, R)
        U = np.empty((Y.shape[0], self.n_u))
        for rows, g in self._groups:
            U[rows] = g.step(Y[rows], R[rows])
        return U


class _LaguerreStack:
    """MPCs of one `laguerre_key`, their matrices stacked on a leading axis."""

    def __init__(self, mpcs):
        self.mpcs = list(mpcs)
        m0 = self.mpcs[0]
        self.n_x, self.n_y, self.n_u = m0.n_x, m0.n_y, m0.n_u
        self.dt = m0.dt
        self._nc = m0._nc
        self._has_rate, self._has_amp = m0._has_rate, m0._has_amp
        for name in ("_Phi_o", "_G_u", "_G_y", "_Psi", "_Psi_r", "_neg_Oinv", "L0T", "dumin", "dumax", "umin",
                     "umax"):
            setattr(self, name, _stacked(self.mpcs, name))
        if self._nc:
            for name in ("M", "_Sel", "_lo0", "_hi0"):
                setattr(self, name, _stacked(self.mpcs, name))
            self._tol = np.array([m._feas_tol for m in self.mpcs])
        self.reset()

    def reset(self) -> None:
        for m in self.mpcs:
            m.reset()
        B = len(self.mpcs)
        self.u = np.zeros((B, self.n_u))
        self.xhat = None
        self.udot = np.zeros((B, self.n_u))
        self.infeasible = np.zeros(B, np.int64)

    def step(self, Y, R) -> np.ndarray:
        if self.xhat is None:
            xhat = np.zeros((Y.shape[0], self.n_x))
            xhat[:, self.n_x - self.n_y:] = Y
        else:
            xhat = mv(self._Phi_o, self.xhat) + mv(self._G_u, self.udot) + mv(self._G_y, Y)
        self.xhat = xhat
        f = mv(self._Psi, xhat) - mv(self._Psi_r, R)
        eta = mv(self._neg_Oinv, f)
        u_prev = self.u
        if self._nc:
            shift = mv(self._Sel, u_prev)
            lo = self._lo0 - shift
            hi = self._hi0 - shift
            Me = mv(self.M, eta)
            tol = self._tol
            need = ((Me - hi).max(axis=1) > tol) | ((lo - Me).max(axis=1) > tol)
            for b in np.flatnonzero(need):
                # the row's own QP (its workspace and warm start): the single controller's path
                x, status = self.mpcs[b]._solve_qp(f[b], eta[b], lo[b], hi[b])
                eta[b] = x
                if status != "optimal":
                    self.infeasible[b] += 1
        # the single controller's clipping, on the stacked bounds
        u, udot = apply_bounds(self, mv(self.L0T, eta), u_prev)
        self.u = u
        self.udot = udot
        return u


class DecentralizedBatch:
    """B `DecentralizedMPC` of one block layout: ``y_s = Post y``, ``r_s = Post r``, the block
    MPCs, ``u = Pre u_s``.  Blocks of one size (the RRC ROV II's two 2 x 2 blocks) are stepped
    as one `LaguerreBatch` of B x blocks rows."""

    def __init__(self, controllers):
        c0 = controllers[0]
        self._in, self._out = c0._in, c0._out
        self.pre = _stacked(controllers, "pre")
        self.post = _stacked(controllers, "post")
        self._postT = np.ascontiguousarray(self.post.transpose(0, 2, 1))
        self.n = c0.n
        self.n_out = self.pre.shape[1]
        nb = len(c0.mpcs)
        self._merged = len({(len(i), len(o)) for i, o in zip(self._in, self._out)}) == 1
        if self._merged:
            # rows lane-major: lane b's block k is row b * nb + k, gathered and scattered by
            # the blocks' joined indices
            self.blocks = [LaguerreBatch([c.mpcs[k] for c in controllers for k in range(nb)])]
            self._out_all = np.concatenate(self._out)
            self._in_all = np.concatenate(self._in)
        else:
            self.blocks = [LaguerreBatch([c.mpcs[k] for c in controllers]) for k in range(nb)]
        self.reset()

    def reset(self) -> None:
        for b in self.blocks:
            b.reset()
        self._us = np.zeros((self.pre.shape[0], self.n))

    def infeasible_counts(self) -> np.ndarray:
        if self._merged:
            return self.blocks[0].infeasible_counts().reshape(self.pre.shape[0], -1).sum(axis=1)
        return sum(b.infeasible_counts() for b in self.blocks)

    def step(self, t, Y, R) -> np.ndarray:
        ys = mv(self.post, Y)
        rs = (R[:, None, :] @ self._postT)[:, 0, :]   # r @ Post^T, as the single controller
        us = self._us
        B = ys.shape[0]
        if self._merged:
            nb = len(self._in)
            yb = ys[:, self._out_all].reshape(B * nb, -1)
            rb = rs[:, self._out_all].reshape(B * nb, -1)
            us[:, self._in_all] = self.blocks[0].step(t, yb, rb).reshape(B, -1)
        else:
            for blk, i, o in zip(self.blocks, self._in, self._out):
                us[:, i] = blk.step(t, ys[:, o], rs[:, o])
        return mv(self.pre, us)
