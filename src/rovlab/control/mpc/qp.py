"""Quadratic programs of the constrained MPC: a thin DAQP wrapper and Hildreth's procedure.

Both solve

    minimise  1/2 x^T H x + f^T x   subject to  blower <= A x <= bupper

(Hildreth in Wang's one-sided form ``M x <= gamma``).  DAQP (Arnström, Bemporad & Axehill 2022,
a dual active-set solver for dense QPs) is the backend of `rovlab.control.mpc.laguerre_mpc`;
Hildreth's dual coordinate ascent (Wang 2009 ch. 2, ``QPhild.m``; ALGORITHMS.md 4e(7)) is kept
as an independent cross-check and as the method the paper's MATLAB code used.

Statuses are plain strings, shared by both: ``"optimal"``, ``"soft-optimal"`` (DAQP, a soft
constraint had to be violated), ``"infeasible"``, ``"iteration-limit"``, ``"cycling"``,
``"unbounded"``, ``"nonconvex"``, ``"overdetermined-initial"``, ``"time-limit"``,
``"unsupported"``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from rovlab.errors import DesignError, InputError

__all__ = ["QPResult", "DAQP_STATUS", "solve_qp_daqp", "DaqpWorkspace", "hildreth", "hildreth_dual"]

DAQP_STATUS = {
    1: "optimal",
    2: "soft-optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration-limit",
    -5: "nonconvex",
    -6: "overdetermined-initial",
    -7: "time-limit",
    -8: "unsupported",
}


@dataclass(frozen=True)
class QPResult:
    """Outcome of one QP solve.

    Attributes
    ----------
    x : ndarray
        The solution (for a failed solve, the solver's last iterate).
    status : str
        See the module docstring.
    iterations : int
    lam : ndarray or None
        Lagrange multipliers (DAQP: one per constraint row, signed; Hildreth: one per row of M,
        >= 0).
    violation : float
        ``max(A x - bupper, blower - A x, 0)``.
    """

    x: np.ndarray
    status: str
    iterations: int
    lam: np.ndarray | None
    violation: float

    @property
    def ok(self) -> bool:
        return self.status == "optimal"


def _import_daqp():
    try:
        import daqp
    except ImportError:  # pragma: no cover - daqp is in the test extra
        raise DesignError("qp = 'daqp' needs the daqp package (pip install daqp, a dependency of rovlab); "
                          "or choose qp = 'hildreth'") from None
    return daqp


def _as_problem(H, f, A, bupper, blower):
    H = np.ascontiguousarray(H, dtype=float)
    f = np.ascontiguousarray(f, dtype=float).reshape(-1)
    n = f.size
    if H.shape != (n, n):
        raise InputError(f"QP: H has shape {H.shape}, expected ({n}, {n}) for {n} variables")
    A = np.ascontiguousarray(A, dtype=float).reshape(-1, n)
    bupper = np.ascontiguousarray(bupper, dtype=float).reshape(-1)
    if bupper.size != A.shape[0]:
        raise InputError(f"QP: bupper has {bupper.size} entries for {A.shape[0]} constraint rows")
    blower = (np.full_like(bupper, -np.inf) if blower is None
              else np.ascontiguousarray(blower, dtype=float).reshape(-1))
    if blower.size != bupper.size:
        raise InputError(f"QP: blower has {blower.size} entries, bupper {bupper.size}")
    return H, f, A, bupper, blower


def _violation(A, x, bupper, blower) -> float:
    if A.shape[0] == 0:
        return 0.0
    Ax = A @ x
    return float(max(0.0, np.max(Ax - bupper), np.max(blower - Ax)))


def solve_qp_daqp(H, f, A, bupper, blower=None, sense=None, **settings) -> QPResult:
    """Solve one QP with ``daqp.solve`` and map its exit flag to a status string.

    Parameters
    ----------
    H : (n, n) positive definite
    f : (n,)
    A : (mc, n)
    bupper, blower : (mc,), ``blower`` defaults to ``-inf``; infinite entries are fine.
    sense : (mc,) int, optional
        DAQP constraint types (0 inequality, 5 equality, 8 soft).
    **settings
        DAQP settings (``primal_tol``, ``iter_limit``, ``rho_soft`` ...).

    Returns
    -------
    QPResult
    """
    daqp = _import_daqp()
    H, f, A, bupper, blower = _as_problem(H, f, A, bupper, blower)
    if sense is not None:
        sense = np.ascontiguousarray(sense, dtype=np.int32).reshape(-1)
    x, _, flag, info = daqp.solve(H, f, A, bupper, blower, sense, **settings)
    x = np.asarray(x, float)
    return QPResult(x, DAQP_STATUS.get(int(flag), f"daqp-exitflag-{int(flag)}"),
                    int(info.get("iterations", 0)), np.asarray(info.get("lam")),
                    _violation(A, x, bupper, blower))


class DaqpWorkspace:
    """A DAQP workspace set up once; each solve changes only the linear term and the bounds.

    The MPC's Hessian and constraint matrix are fixed by the design, so the factorisation DAQP
    does in ``setup`` is reused, and its active set from the previous step is the warm start of
    the next (receding-horizon problems change little between samples).

    Parameters
    ----------
    H, A : fixed problem data.
    soft : bool
        Mark every constraint soft (DAQP sense 8, penalised slack); used only as the fallback of
        an infeasible hard problem, because DAQP's penalty is quadratic and so lets an *active*
        soft constraint move by about ``rho_soft * multiplier`` even when the hard problem is
        feasible.
    **settings : DAQP settings.
    """

    def __init__(self, H, A, bupper, blower, soft: bool = False, **settings):
        daqp = _import_daqp()
        H = np.ascontiguousarray(H, dtype=float)
        n = H.shape[0]
        A = np.ascontiguousarray(A, dtype=float).reshape(-1, n)
        self._H, self._A = H, A
        self._bu0 = np.ascontiguousarray(bupper, dtype=float).reshape(-1)
        self._bl0 = np.ascontiguousarray(blower, dtype=float).reshape(-1)
        self._sense = (np.full(A.shape[0], 8, dtype=np.int32) if soft
                       else np.zeros(A.shape[0], dtype=np.int32))
        known = set(daqp.Model().settings)
        unknown = set(settings) - known
        if unknown:
            raise InputError(f"DAQP settings {sorted(unknown)} do not exist; known: {sorted(known)}")
        self._settings = dict(settings)
        self._daqp = daqp
        self.model = None
        self.reset()

    def __reduce__(self):
        # the DAQP model holds C memory that can be neither copied nor pickled: a copy (deepcopy
        # of a controller, one per lane of a batch or a gym baseline policy) is built again from
        # the problem's definition, its warm start afresh (as after `reset`)
        return (_rebuild_workspace, (self._H, self._A, self._bu0, self._bl0, bool(self._sense.any()),
                                     dict(self._settings)))

    def reset(self) -> None:
        """Set the problem up afresh (forgets the warm-start active set)."""
        self.model = self._daqp.Model()
        if self._settings:
            s = self.model.settings
            s.update(self._settings)
            self.model.settings = s
        flag, _ = self.model.setup(self._H, np.zeros(self._H.shape[0]), self._A,
                                   self._bu0.copy(), self._bl0.copy(), self._sense.copy())
        if flag < 0:
            raise DesignError(f"DAQP could not set up the MPC QP (exit flag {flag}: "
                              f"{DAQP_STATUS.get(flag, 'unknown')}); is Omega positive definite?")

    def solve(self, f, bupper, blower) -> tuple[np.ndarray, int]:
        """Solve with new ``f`` and bounds; returns ``(x, daqp exit flag)`` (hot path)."""
        m = self.model
        m.update(f=f, bupper=bupper, blower=blower)
        x, _, flag, _ = m.solve()
        return x, flag


def _rebuild_workspace(H, A, bupper, blower, soft, settings) -> "DaqpWorkspace":
    """`DaqpWorkspace` from its definition (`DaqpWorkspace.__reduce__`)."""
    return DaqpWorkspace(H, A, bupper, blower, soft=soft, **settings)


@njit(cache=True)
def hildreth_dual(Hd, K, lam, kmax, tol):  # pragma: no cover - compiled
    """Hildreth's coordinate ascent on the dual, in place on ``lam``.

    Maximises ``-1/2 lam^T Hd lam - lam^T K`` over ``lam >= 0`` one coordinate at a time
    (Wang 2009 ch. 2): ``lam_i = max(0, -(K_i + sum_{j != i} Hd_ij lam_j) / Hd_ii)``.  A row with
    ``Hd_ii = 0`` (a zero row of M) cannot be helped by its multiplier and keeps ``lam_i = 0``.
    Stops when ``||lam - lam_prev||^2 < tol``.  Returns ``(iterations, converged)``.
    """
    n = K.size
    dmax = 0.0
    for i in range(n):
        if Hd[i, i] > dmax:
            dmax = Hd[i, i]
    zero = 1e-14 * dmax
    for km in range(kmax):
        change = 0.0
        for i in range(n):
            hii = Hd[i, i]
            if hii <= zero:
                continue
            w = K[i]
            for j in range(n):
                w += Hd[i, j] * lam[j]
            w -= hii * lam[i]
            la = -w / hii
            if la < 0.0:
                la = 0.0
            d = la - lam[i]
            change += d * d
            lam[i] = la
        if change < tol:
            return km + 1, True
    return kmax, False


def hildreth(E, F, M, gamma, kmax: int = 38, tol: float = 1e-8) -> QPResult:
    """Hildreth's QP procedure (Wang 2009 ch. 2, ``QPhild.m``; ALGORITHMS 4e(7)).

    Minimise ``1/2 x^T E x + x^T F`` subject to ``M x <= gamma``:

    1. ``x = -E^-1 F``; if it satisfies the constraints it is the answer.
    2. ``Hd = M E^-1 M^T``, ``K = gamma + M E^-1 F``; coordinate ascent on the dual
       (`hildreth_dual`) for at most ``kmax`` sweeps.
    3. ``x = -E^-1 (F + M^T lam)``.

    On conflicting constraints the dual diverges and the iteration stops at ``kmax`` with a
    compromise, not an error: this is why Wang uses it on-line.  Wang's code stops at
    ``||dlam||^2 < 10e-8``; the default ``tol`` here is 1e-8.

    Parameters
    ----------
    E : (n, n) positive definite
    F : (n,)
    M : (mc, n)
    gamma : (mc,); rows with ``gamma = +inf`` are dropped.
    kmax : int, maximum sweeps (Wang: 38).
    tol : float, stopping threshold on the squared change of the multipliers.

    Returns
    -------
    QPResult
        status ``"optimal"`` when the result satisfies ``M x <= gamma`` within
        ``1e-6 (1 + |gamma|)``, ``"iteration-limit"`` when the sweeps ran out without it
        (infeasible or slowly converging), ``"infeasible"`` when the sweeps converged to a point
        that still violates a row (a zero row of M with ``gamma < 0``).
    """
    E = np.ascontiguousarray(E, dtype=float)
    F = np.ascontiguousarray(F, dtype=float).reshape(-1)
    n = F.size
    if E.shape != (n, n):
        raise InputError(f"hildreth: E has shape {E.shape}, expected ({n}, {n})")
    M = np.ascontiguousarray(M, dtype=float).reshape(-1, n)
    gamma = np.ascontiguousarray(gamma, dtype=float).reshape(-1)
    if gamma.size != M.shape[0]:
        raise InputError(f"hildreth: gamma has {gamma.size} entries for {M.shape[0]} rows of M")
    if kmax < 1:
        raise InputError(f"hildreth: kmax = {kmax} must be >= 1")
    keep = np.isfinite(gamma)
    if np.any(np.isneginf(gamma)):
        raise InputError("hildreth: gamma has -inf entries (a row that can never hold)")
    Mk, gk = M[keep], gamma[keep]
    Einv_F = np.linalg.solve(E, F)
    x = -Einv_F
    lam_full = np.zeros(M.shape[0])
    slack_tol = 1e-6 * (1.0 + np.abs(gk))
    if Mk.shape[0] == 0 or np.all(Mk @ x - gk <= slack_tol):
        return QPResult(x, "optimal", 0, lam_full, max(0.0, float(np.max(Mk @ x - gk, initial=0.0))))
    Einv_MT = np.linalg.solve(E, Mk.T)
    Hd = np.ascontiguousarray(Mk @ Einv_MT)
    K = np.ascontiguousarray(gk + Mk @ Einv_F)
    lam = np.zeros(Mk.shape[0])
    it, converged = hildreth_dual(Hd, K, lam, int(kmax), float(tol))
    x = -Einv_F - Einv_MT @ lam
    viol = Mk @ x - gk
    lam_full[keep] = lam
    vmax = max(0.0, float(np.max(viol)))
    if np.all(viol <= slack_tol):
        status = "optimal"
    else:
        status = "infeasible" if converged else "iteration-limit"
    return QPResult(x, status, int(it), lam_full, vmax)
