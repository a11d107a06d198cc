"""B controllers of one law stepped together in numpy: the laws that solve a QP each sample.

The compiled laws (`rovlab.control.kernels`) run inside the batched loop itself.  The constrained
MPC cannot: its QP is solved by DAQP, a C library called from Python.  What can be batched is
everything around the QP: `batched` stacks the matrices of B structurally equal controllers
(``(B, n, m)`` arrays) and steps them with stacked matrix products, and only the lanes whose
unconstrained optimum violates a constraint call their own QP workspace, as `simulate` would.
A stacked product ``A[b] @ x[b]`` is the very BLAS call the single controller makes (numpy
calls it slice by slice), so each lane computes bit for bit what its own controller computes
(tested against `simulate`).

Lanes of different structure (an MPC with N = 2 beside one with N = 8, another block layout)
are grouped, each group stacked on its own (`GroupedLaw`).

`batched(controllers)` returns None for a law it does not know; the caller then runs each
controller on its own.  Known today: `rovlab.control.vehicle_channels.VelocityChannels` around a
`rovlab.control.mpc.decentralized.DecentralizedMPC` of `rovlab.control.mpc.laguerre_mpc.LaguerreMPC`
blocks (the ``mpc-velocity`` preset, paper 000's gain sweeps).
"""

from __future__ import annotations

import numpy as np

__all__ = ["batched", "batch_key", "GroupedLaw", "mv"]


def mv(A, x):
    """Stacked matrix-vector product: ``(B, n, m) @ (B, m) -> (B, n)``, lane b exactly ``A[b] @ x[b]``."""
    return (A @ x[..., None])[..., 0]


def structure(c):
    """A hashable key: controllers with equal keys stack into one batched law (None: unknown law)."""
    from rovlab.control.mpc.batch import decentralized_key
    from rovlab.control.mpc.decentralized import DecentralizedMPC
    from rovlab.control.mpc.laguerre_mpc import LaguerreMPC
    from rovlab.control.vehicle_channels import VelocityChannels

    if type(c) is VelocityChannels:
        inner = structure(c.inner)
        return None if inner is None else ("velocity", tuple(c._idx), c.output_kind, c.channels.dofs, inner)
    if type(c) is DecentralizedMPC:
        return decentralized_key(c) if all(type(m) is LaguerreMPC for m in c.mpcs) else None
    if type(c) is LaguerreMPC:
        return ("laguerre", c.n_u)     # of any size: `LaguerreBatch` groups them by their own key
    return None


def batch_key(c):
    """A hashable key of ``c``'s whole structure (the block MPCs' sizes included), or None for a
    law `batched` does not know.  Controllers with equal keys share every stacked product, so a
    batch of them costs about what one of them costs; a batch of many keys costs about one
    controller per key (the sweep engine batches equal keys only)."""
    from rovlab.control.mpc.batch import laguerre_key
    from rovlab.control.mpc.laguerre_mpc import LaguerreMPC

    top = structure(c)
    if top is None:
        return None
    inner, todo = [], [c]
    while todo:
        x = todo.pop(0)
        if type(x) is LaguerreMPC:
            inner.append(laguerre_key(x))
        todo += [getattr(x, "inner")] if hasattr(x, "inner") else list(getattr(x, "mpcs", ()))
    return top, tuple(inner)


def _stack(controllers):
    """The batched law of structurally equal ``controllers`` (`structure` equal, not None)."""
    from rovlab.control.mpc.batch import DecentralizedBatch, LaguerreBatch
    from rovlab.control.mpc.decentralized import DecentralizedMPC
    from rovlab.control.mpc.laguerre_mpc import LaguerreMPC
    from rovlab.control.vehicle_channels import VelocityChannels

    c0 = controllers[0]
    if type(c0) is VelocityChannels:
        return VelocityBatch(controllers, _stack([c.inner for c in controllers]))
    if type(c0) is DecentralizedMPC:
        return DecentralizedBatch(controllers)
    if type(c0) is LaguerreMPC:
        return LaguerreBatch(controllers)
    raise TypeError(type(c0).__name__)  # pragma: no cover - structure() said it was known


def batched(controllers):
    """The B ``controllers`` as one law ``step(t, Y (B, 12), R (B, 12)) -> (B, n_out)``, or None
    when one of them is of a law this module does not batch."""
    keys = [structure(c) for c in controllers]
    if not controllers or any(k is None for k in keys):
        return None
    groups: dict = {}
    for b, k in enumerate(keys):
        groups.setdefault(k, []).append(b)
    return GroupedLaw(len(controllers), [(np.array(idx), _stack([controllers[b] for b in idx]))
                                         for idx in groups.values()])


class GroupedLaw:
    """Lanes in groups of one structure, each group a stacked law; `step` fills every lane."""

    def __init__(self, B: int, groups):
        self.B = B
        self.groups = groups
        self.n_out = groups[0][1].n_out
        if any(g.n_out != self.n_out for _, g in groups):
            raise ValueError("controllers of one batch command different numbers of signals")

    def reset(self) -> None:
        for _, g in self.groups:
            g.reset()

    def step(self, t: float, Y, R) -> np.ndarray:
        if len(self.groups) == 1:
            return self.groups[0][1].step(t, Y, R)
        U = np.empty((self.B, self.n_out))
        for idx, g in self.groups:
            U[idx] = g.step(t, Y[idx], R[idx])
        return U

    def infeasible_counts(self) -> np.ndarray:
        """(B,) block-samples whose hard constraints could not be met, per lane."""
        out = np.zeros(self.B, np.int64)
        for idx, g in self.groups:
            out[idx] = g.infeasible_counts()
        return out


class VelocityBatch:
    """`VelocityChannels` of B lanes: the controlled DOFs' measurements and set points in, the
    vehicle's command out."""

    def __init__(self, controllers, inner):
        c0 = controllers[0]
        self.inner = inner
        self._idx = np.asarray(c0._idx)
        self._cols = np.asarray(c0.channels.index)
        self._thrust = c0.output_kind == "thrust"
        self.n_out = inner.n_out if self._thrust else 6

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t, Y, R):
        u = self.inner.step(t, Y[:, self._idx], R[:, self._idx])
        if self._thrust:
            return u
        tau = np.zeros((u.shape[0], 6))
        tau[:, self._cols] = u
        return tau

    def infeasible_counts(self):
        return self.inner.infeasible_counts()
