"""Constrained thrust allocation: the weighted pseudo-inverse, and a bounded least-squares QP.

The thrusters produce the generalised force ``tau = T f`` (`rovlab.model.thrusters`; Fossen 2021
eq 11.7), each thrust limited to ``f_min <= f <= f_max`` (reverse and forward limits may
differ).  Allocation inverts this map.

Unconstrained (Fossen 2021, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed.,
sec. 11.2.2; Johansen & Fossen 2013, "Control allocation - a survey", Automatica 49(5), the
generalised-inverse methods).  With ``W = diag(weights)`` weighting the residual of the
generalised force, the weighted pseudo-inverse

    P_W = pinv(W T) W,        f_u = P_W tau,

gives, among the thrusts minimising ``||W (T f - tau)||``, the one of least ``||f||``.  When
``T T^T`` is invertible this is Fossen's ``T^T (T T^T)^-1`` (every weight then gives the same
``f_u``); for a tall or rank-deficient ``T`` it is the least-squares answer, and with unit
weights it is exactly `numpy.linalg.pinv`.  ``tau_best = T f_u`` is the part of ``tau`` the
layout can produce at all; ``tau - tau_best`` is unreachable by any thrust.

Constrained (Fossen 2021 sec. 11.2, the allocation QP with a slack ``s = T f - tau``, eq 11.38;
Johansen & Fossen 2013, the quadratic-programming formulations): when ``f_u`` leaves the box,

    minimise   1/2 ||W (T f - tau)||^2 + 1/2 eps ||f||^2      subject to  f_min <= f <= f_max,

i.e. the slack is priced much higher than thrust (``eps`` small), so the limits are traded for
the smallest weighted wrench error, and the thrust term only picks one answer when
``n > rank T``.  ``eps = regularization * trace(T^T W^2 T) / n`` keeps the Hessian
``H = T^T W^2 T + eps I`` positive definite; it is factorised once by DAQP (Arnström, Bemporad &
Axehill 2022) in simple-bound mode (no constraint rows, only variable bounds), and each solve
changes only the linear term ``-T^T W^2 tau`` (warm-started from the previous active set).

``method = "clip"`` instead clips ``f_u`` thruster by thruster: what a vehicle without an
allocator does physically, kept as the baseline the QP is measured against.

Capacity and box (Johansen & Fossen 2013, the attainable set of generalised forces): `capacity`
gives, per listed DOF, the extreme force the thrust box can produce with the other listed DOFs
held at zero (linear programs); `box` the largest box of demands, proportional to the capacity,
that the pseudo-inverse allocates without saturating any thruster.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass

import numpy as np
from numba import njit

from rovlab.errors import DesignError, InputError

__all__ = ["AllocationResult", "ThrustAllocator", "DOF_NAMES", "LIMITED_TOL"]

DOF_NAMES = ("X", "Y", "Z", "K", "M", "N")

#: relative shortfall above which a result counts as ``limited`` (the QP's regularisation alone
#: leaves a relative residual of order ``regularization``, 1e-9 by default, far below this)
LIMITED_TOL = 1e-6

_DAQP_STATUS = {
    1: "optimal", 2: "soft-optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
    -4: "iteration-limit", -5: "nonconvex", -6: "overdetermined-initial", -7: "time-limit",
    -8: "unsupported",
}


@njit(cache=True)
def _within(f, lo, hi):  # pragma: no cover - compiled
    """True when ``lo <= f <= hi`` entry by entry (False on NaN)."""
    for j in range(f.shape[0]):
        if not (f[j] >= lo[j] and f[j] <= hi[j]):
            return False
    return True


@njit(cache=True)
def _all_finite(x):  # pragma: no cover - compiled
    for v in x:
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True)
def _clip_inplace(x, lo, hi):  # pragma: no cover - compiled
    for j in range(x.shape[0]):
        if x[j] < lo[j]:
            x[j] = lo[j]
        elif x[j] > hi[j]:
            x[j] = hi[j]
    return x


@njit(cache=True)
def _snap_inplace(x, lam, lo, hi):  # pragma: no cover - compiled
    """Put the thrusts DAQP holds active (multiplier > 0 upper, < 0 lower) exactly on their
    bound (DAQP returns them to within round-off), and clip the free ones (DAQP accepts them up
    to ``primal_tol`` past a bound)."""
    for j in range(x.shape[0]):
        if lam[j] > 0.0:
            x[j] = hi[j]
        elif lam[j] < 0.0:
            x[j] = lo[j]
        elif x[j] < lo[j]:
            x[j] = lo[j]
        elif x[j] > hi[j]:
            x[j] = hi[j]
    return x


@dataclass(frozen=True)
class AllocationResult:
    """One allocation and what the thrust limits cost.

    Attributes
    ----------
    f : (n,) ndarray
        Thrust demands, within ``[f_min, f_max]``.
    tau : (6,) ndarray
        ``T @ f``, the generalised force they produce.
    tau_best : (6,) ndarray
        ``T @ f_u`` with ``f_u = P_W tau_d`` the unconstrained (weighted least-squares)
        allocation: what the layout gives without limits.
    limited : bool
        The limits changed the produced force: ``shortfall > LIMITED_TOL``.  False when the
        unconstrained answer was within limits, and also when it was not but the QP found other
        thrusts (redistribution in the null space of ``T``) that produce ``tau_best`` anyway.
    shortfall : float
        ``||W (tau_best - tau)|| / max(||W tau_best||, 1e-12)``: how much the limits cost;
        exactly 0 for ``method == "pseudo-inverse"``, of order ``regularization`` for a QP
        result that is not limited.
    unreachable : float
        ``||W (tau_d - tau_best)|| / max(||W tau_d||, 1e-12)``: the part of the demand no
        thrust can produce (nonzero only for demands outside the range of ``T``).
    method : str
        ``"pseudo-inverse"`` (the unconstrained answer was within limits and is returned
        unchanged), ``"qp"`` or ``"clip"``.
    """

    f: np.ndarray
    tau: np.ndarray
    tau_best: np.ndarray
    limited: bool
    shortfall: float
    unreachable: float
    method: str


def _finite_real(name, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r} is not a number") from None
    if not np.isfinite(x):
        raise InputError(f"{name} = {x} must be finite")
    return x


def _entries(mask) -> str:
    idx = np.flatnonzero(mask)
    shown = ", ".join(str(i) for i in idx[:8])
    return f"[{shown}{', ...' if idx.size > 8 else ''}]"


def _limit_vector(name, value, n) -> np.ndarray:
    try:
        v = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers, got {value!r}") from None
    if v.ndim == 0:
        v = np.full(n, float(v))
    if v.shape != (n,):
        raise InputError(f"{name} has shape {v.shape}, expected ({n},) for the {n} thrusters "
                         "(columns of T), or a scalar")
    bad = ~np.isfinite(v)
    if bad.any():
        raise InputError(f"{name} has non-finite entries at thrusters {_entries(bad)}: "
                         f"{v[bad].tolist()}")
    return v


class ThrustAllocator:
    """Thrust allocation within per-thruster limits (Fossen 2021 sec. 11.2; Johansen & Fossen 2013).

    Parameters
    ----------
    T : (6, n) array_like
        Thruster configuration matrix, ``tau = T f`` (Fossen 2021 eq 11.7), finite.
    f_min, f_max : (n,) array_like or scalar
        Reverse and forward thrust limits, ``f_min < 0 < f_max`` entry by entry (so ``f = 0``
        is always allowed); a scalar applies to every thruster.
    weights : (6,) array_like, optional
        Positive weights of the generalised-force residual ``W = diag(weights)`` (default ones):
        a DOF with a larger weight is served first when the limits force a compromise.  (They
        do not change ``f_u`` when ``T`` has rank 6 and ``tau`` is in its range.)
    method : {"qp", "clip"}
        What to do when the unconstrained answer leaves the limits: the bounded least-squares
        QP (default) or clipping each thruster.
    regularization : float
        ``eps = regularization * trace(T^T W^2 T) / n`` is the thrust penalty of the QP; >= 0,
        and > 0 when ``W T`` does not have full column rank (else the QP is not strictly
        convex).

    Attributes
    ----------
    T, f_min, f_max, weights : ndarray (read-only copies)
    n : int, number of thrusters
    rank : int, rank of ``T``
    method : str
    eps : float, the QP's thrust penalty
    """

    def __init__(self, T, f_min, f_max, *, weights=None, method="qp", regularization=1e-9):
        try:
            T = np.array(T, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"T must be a (6, n) array of numbers, got {T!r}") from None
        if T.ndim != 2 or T.shape[0] != 6 or T.shape[1] < 1:
            raise InputError(f"T has shape {T.shape}, expected (6, n) with n >= 1 thrusters "
                             "(rows X Y Z K M N)")
        bad = ~np.isfinite(T)
        if bad.any():
            where = [(int(i), int(j)) for i, j in zip(*np.nonzero(bad))][:8]
            raise InputError(f"T has non-finite entries at (row, thruster) {where}")
        n = T.shape[1]
        f_min = _limit_vector("f_min", f_min, n)
        f_max = _limit_vector("f_max", f_max, n)
        if np.any(f_min >= 0):
            bad = f_min >= 0
            raise InputError(f"f_min must be < 0 for every thruster; thrusters {_entries(bad)} "
                             f"have f_min = {f_min[bad].tolist()}")
        if np.any(f_max <= 0):
            bad = f_max <= 0
            raise InputError(f"f_max must be > 0 for every thruster; thrusters {_entries(bad)} "
                             f"have f_max = {f_max[bad].tolist()}")
        if weights is None:
            w = np.ones(6)
        else:
            try:
                w = np.array(weights, dtype=float)
            except (TypeError, ValueError):
                raise InputError(f"weights must be 6 positive numbers, got {weights!r}") from None
            if w.shape != (6,):
                raise InputError(f"weights has shape {w.shape}, expected (6,) (one per DOF "
                                 "X Y Z K M N)")
            bad = ~(np.isfinite(w) & (w > 0))
            if bad.any():
                names = [DOF_NAMES[i] for i in np.flatnonzero(bad)]
                raise InputError(f"weights must be finite and > 0; entries {_entries(bad)} "
                                 f"({' '.join(names)}) are {w[bad].tolist()}")
        if not isinstance(method, str) or method not in ("qp", "clip"):
            raise InputError(f"method = {method!r}; choose 'qp' or 'clip'")
        reg = _finite_real("regularization", regularization)
        if reg < 0:
            raise InputError(f"regularization = {reg} must be >= 0")

        WT = w[:, None] * T
        P = np.ascontiguousarray(np.linalg.pinv(WT) * w[None, :])
        self._T = T
        self._WT = WT
        self._P = P
        self._w = w
        self._lo = np.ascontiguousarray(f_min)
        self._hi = np.ascontiguousarray(f_max)
        self._n = n
        self._rank = int(np.linalg.matrix_rank(T))
        self._method = method
        self._reg = reg
        self._eps = reg * float(np.sum(WT * WT)) / n      # trace(T^T W^2 T) = ||W T||_F^2
        self._G = np.ascontiguousarray(-(WT.T * w[None, :]))   # linear term of the QP: G @ tau
        H = WT.T @ WT + self._eps * np.eye(n)
        self._H = np.ascontiguousarray(0.5 * (H + H.T))
        for a in (self._T, self._P, self._w):
            a.setflags(write=False)
        # the bound check gets the writable arrays (numba dispatches faster on them); the
        # properties hand out read-only views
        self._lo_view, self._hi_view = self._lo.view(), self._hi.view()
        self._lo_view.setflags(write=False)
        self._hi_view.setflags(write=False)
        self._model = None
        self._cap_cache: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}
        if method == "qp":
            try:
                np.linalg.cholesky(self._H)
            except np.linalg.LinAlgError:
                raise InputError(
                    f"regularization = {reg} leaves the QP Hessian T^T W^2 T + eps I singular "
                    f"(rank T = {self._rank} < {n} thrusters); use regularization > 0") from None
            self._setup_qp()
        # compile / load the fast path now, not inside the first control step
        _within(np.zeros(n), self._lo, self._hi)
        _all_finite(np.zeros(6))
        _clip_inplace(np.zeros(n), self._lo, self._hi)
        _snap_inplace(np.zeros(n), np.zeros(n), self._lo, self._hi)

    # ---------------------------------------------------------------- properties
    @property
    def T(self) -> np.ndarray:
        return self._T

    @property
    def f_min(self) -> np.ndarray:
        return self._lo_view

    @property
    def f_max(self) -> np.ndarray:
        return self._hi_view

    @property
    def weights(self) -> np.ndarray:
        return self._w

    @property
    def n(self) -> int:
        return self._n

    @property
    def rank(self) -> int:
        return self._rank

    @property
    def method(self) -> str:
        return self._method

    @property
    def eps(self) -> float:
        return self._eps

    @property
    def pseudo_inverse(self) -> np.ndarray:
        """``P_W = pinv(W T) W`` (n, 6), the unconstrained allocation (Fossen 2021 sec. 11.2.2)."""
        return self._P

    # ---------------------------------------------------------------- QP
    def _setup_qp(self) -> None:
        try:
            import daqp
        except ImportError:  # pragma: no cover - daqp is a dependency
            raise DesignError("method = 'qp' needs the daqp package (pip install daqp); "
                              "or use method = 'clip'") from None
        model = daqp.Model()
        n = self._n
        # no constraint rows: the n bounds are DAQP's simple bounds (bounds beyond the rows of A)
        flag, _ = model.setup(self._H, np.zeros(n), np.zeros((0, n)), self._hi.copy(),
                              self._lo.copy(), np.zeros(n, dtype=np.int32))
        if flag < 0:
            raise DesignError(f"DAQP could not set up the allocation QP (exit flag {flag}: "
                              f"{_DAQP_STATUS.get(flag, 'unknown')})")
        self._model = model

    def _qp(self, tau: np.ndarray) -> np.ndarray:
        lin = self._G @ tau
        m = self._model
        m.update(f=lin)
        x, _, flag, info = m.solve()
        if flag < 1:
            # forget the warm-start active set and try once from scratch
            self._setup_qp()
            m = self._model
            m.update(f=lin)
            x, _, flag, info = m.solve()
            if flag < 1:
                raise DesignError(f"the allocation QP failed: DAQP exit flag {int(flag)} "
                                  f"({_DAQP_STATUS.get(int(flag), 'unknown')}) for tau = "
                                  f"{tau.tolist()}")
        x = np.asarray(x, dtype=float)
        lam = info.get("lam") if isinstance(info, dict) else None
        if lam is None or np.shape(lam) != x.shape:
            return _clip_inplace(x, self._lo, self._hi)
        return _snap_inplace(x, np.asarray(lam, dtype=float), self._lo, self._hi)

    def _check_tau(self, tau) -> np.ndarray:
        try:
            t = np.asarray(tau, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"tau must be 6 numbers (X Y Z K M N), got {tau!r}") from None
        if t.shape != (6,):
            raise InputError(f"tau has shape {t.shape}, expected (6,) (X Y Z K M N)")
        if not _all_finite(t):
            bad = ~np.isfinite(t)
            names = " ".join(DOF_NAMES[i] for i in np.flatnonzero(bad))
            raise InputError(f"tau has non-finite entries at DOFs {_entries(bad)} ({names}): "
                             f"{t.tolist()}")
        return t

    # ---------------------------------------------------------------- allocation
    def __reduce__(self):
        # the DAQP model holds C memory that can neither be copied nor pickled: a copy (deepcopy,
        # dask transport, a Gymnasium env spec) rebuilds the allocator from its definition
        return (_rebuild_allocator, (self._T, self._lo, self._hi, self._w, self._method, self._reg))

    def allocate(self, tau) -> np.ndarray:
        """Thrust demands ``f`` for the generalised force ``tau``: the ``f`` of `solve`.

        The fast path (unconstrained answer within limits) is a matrix-vector product and a
        bound check; only a saturating demand reaches the QP (or the clip).
        """
        t = self._check_tau(tau)
        f = self._P.dot(t)
        if _within(f, self._lo, self._hi):
            return f
        if self._method == "clip":
            return _clip_inplace(f, self._lo, self._hi)
        return self._qp(t)

    def solve(self, tau) -> AllocationResult:
        """Allocate ``tau`` (6,) and report what the limits and the layout cost.

        Returns
        -------
        AllocationResult
            ``f = P_W tau`` unchanged (method ``"pseudo-inverse"``) when it is within
            ``[f_min, f_max]``; otherwise the QP minimiser or the clipped ``f_u``.

        Raises
        ------
        InputError
            ``tau`` is not 6 finite numbers.
        DesignError
            DAQP failed on the QP (not expected for a box).
        """
        t = self._check_tau(tau)
        f_u = self._P.dot(t)
        w = self._w
        tau_best = self._T @ f_u
        unreachable = float(np.linalg.norm(w * (t - tau_best)) / max(np.linalg.norm(w * t), 1e-12))
        if _within(f_u, self._lo, self._hi):
            return AllocationResult(f_u, tau_best, tau_best, False, 0.0, unreachable,
                                    "pseudo-inverse")
        if self._method == "clip":
            f = np.clip(f_u, self._lo, self._hi)
        else:
            f = self._qp(t)
        tau_f = self._T @ f
        shortfall = float(np.linalg.norm(w * (tau_best - tau_f))
                          / max(np.linalg.norm(w * tau_best), 1e-12))
        return AllocationResult(f, tau_f, tau_best, shortfall > LIMITED_TOL, shortfall,
                                unreachable, self._method)

    # ---------------------------------------------------------------- capacity and box
    def _check_dofs(self, dofs) -> tuple[int, ...]:
        if isinstance(dofs, (str, bytes)):
            raise InputError(f"dofs = {dofs!r} must be a sequence of DOF indices 0..5 (X Y Z K M N)")
        try:
            seq = list(dofs)
        except TypeError:
            raise InputError(f"dofs = {dofs!r} must be a sequence of DOF indices 0..5 "
                             "(X Y Z K M N)") from None
        out = []
        for d in seq:
            if isinstance(d, (bool, np.bool_)):
                raise InputError(f"dofs = {seq!r}: {d!r} is not a DOF index 0..5")
            try:
                i = operator.index(d)
            except TypeError:
                raise InputError(f"dofs = {seq!r}: {d!r} is not an integer DOF index 0..5") from None
            if not 0 <= i <= 5:
                raise InputError(f"dofs = {seq!r}: {i} is not a DOF index 0..5 (X Y Z K M N)")
            out.append(i)
        if not out:
            raise InputError("dofs is empty; list at least one DOF index 0..5")
        if len(set(out)) != len(out):
            raise InputError(f"dofs = {seq!r} repeats a DOF")
        return tuple(out)

    def capacity(self, dofs) -> tuple[np.ndarray, np.ndarray]:
        """Extreme generalised forces the thrust box can produce, DOF by DOF.

        For each ``dofs[k]``: ``hi[k]`` is the largest and ``lo[k]`` the most negative force in
        that DOF over ``f_min <= f <= f_max`` with the other listed DOFs producing zero force
        and the unlisted DOFs free (linear programs, `scipy.optimize.linprog` with HiGHS): the
        axis intercepts of the attainable set of Johansen & Fossen 2013.  It is what *some*
        allocation can produce, not what the pseudo-inverse produces (see `box`).

        Parameters
        ----------
        dofs : sequence of int
            Distinct DOF indices 0..5 (X Y Z K M N).

        Returns
        -------
        lo, hi : (len(dofs),) ndarray
            ``lo <= 0 <= hi``.
        """
        key = self._check_dofs(dofs)
        if key not in self._cap_cache:
            from scipy.optimize import linprog

            T = self._T
            bounds = list(zip(self._lo.tolist(), self._hi.tolist()))
            lo = np.zeros(len(key))
            hi = np.zeros(len(key))
            for k, i in enumerate(key):
                others = [j for j in key if j != i]
                A_eq = T[others] if others else None
                b_eq = np.zeros(len(others)) if others else None
                for sign, out in ((-1.0, hi), (1.0, lo)):
                    r = linprog(sign * T[i], A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
                    if r.status != 0:
                        raise DesignError(f"capacity LP for DOF {DOF_NAMES[i]} failed: {r.message}")
                    out[k] = sign * r.fun
            # HiGHS may return -0.0 or a 1e-15 sign error for a DOF that cannot be produced
            self._cap_cache[key] = (np.minimum(lo, 0.0), np.maximum(hi, 0.0))
        lo, hi = self._cap_cache[key]
        return lo.copy(), hi.copy()

    def box_scale(self, dofs) -> float:
        """Largest ``s`` such that the pseudo-inverse maps every point of ``s`` x capacity box
        within the thrust limits.

        The box is ``{tau : tau[dofs] in [s lo_cap, s hi_cap], other DOFs 0}``.  Thrust ``j``
        of ``P_W tau`` is linear in ``tau``, so over the box it is extremal at a vertex:
        ``max f_j = s a_j``, ``min f_j = s b_j`` with ``a_j = sum_i max(P_ji lo_i, P_ji hi_i)``
        and ``b_j = sum_i min(P_ji lo_i, P_ji hi_i)``, whence
        ``s = min_j min(f_max_j / a_j, f_min_j / b_j)``.  ``inf`` when no listed DOF has any
        capacity (the box is the origin).

        ``s <= 1`` whenever the box lies in the range of ``T``.  Along a DOF the layout can only
        partly produce (RRC ROV II sway), the pseudo-inverse produces less than the demand, so
        ``s`` may exceed 1: the box is then what the allocation handles without saturating, not
        what it produces.
        """
        key = self._check_dofs(dofs)
        lo, hi = self.capacity(key)
        Pd = self._P[:, list(key)]
        a = np.sum(np.maximum(Pd * lo, Pd * hi), axis=1)
        b = np.sum(np.minimum(Pd * lo, Pd * hi), axis=1)
        with np.errstate(divide="ignore"):
            up = np.where(a > 0, self._hi / np.where(a > 0, a, 1.0), np.inf)
            dn = np.where(b < 0, self._lo / np.where(b < 0, b, -1.0), np.inf)
        return float(min(np.min(up), np.min(dn)))

    def box(self, dofs, fraction=None) -> tuple[np.ndarray, np.ndarray]:
        """A box of generalised forces over ``dofs`` (the others zero) that the unconstrained
        allocation ``P_W`` maps within the thrust limits.

        Parameters
        ----------
        dofs : sequence of int
            Distinct DOF indices 0..5 (X Y Z K M N).
        fraction : float in (0, 1], optional
            Shrink the largest such box by this factor (a margin); default 1.

        Returns
        -------
        lo, hi : (len(dofs),) ndarray
            ``s * lo_cap``, ``s * hi_cap`` with ``lo_cap, hi_cap = capacity(dofs)`` and
            ``s = fraction * box_scale(dofs)``.
        """
        if fraction is None:
            frac = 1.0
        else:
            frac = _finite_real("fraction", fraction)
            if not 0.0 < frac <= 1.0:
                raise InputError(f"fraction = {frac} must be in (0, 1]")
        lo, hi = self.capacity(dofs)
        s = self.box_scale(dofs)
        if not np.isfinite(s):          # no capacity at all: the box is the origin
            return np.zeros_like(lo), np.zeros_like(hi)
        return frac * s * lo, frac * s * hi

    def __repr__(self) -> str:
        return (f"ThrustAllocator(n={self._n}, rank={self._rank}, method={self._method!r}, "
                f"weights={self._w.tolist()})")


def _rebuild_allocator(T, f_min, f_max, weights, method, regularization):
    """`ThrustAllocator` from its definition (`ThrustAllocator.__reduce__`)."""
    return ThrustAllocator(T, f_min, f_max, weights=weights, method=method, regularization=regularization)
