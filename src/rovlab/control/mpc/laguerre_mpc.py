"""Continuous-time model predictive control with Laguerre functions (Wang 2009, ch. 6-8).

The design follows ALGORITHMS.md 4e and paper 000's "Decentralized MPC" recipe, on a generic
continuous LTI plant ``xm' = Am xm + Bm u, y = Cm xm`` (a later step wraps it per Edmunds block
of the vehicle):

1. **Augmented model in the control derivative** (ch. 6; 4e(1)): ``X = [xm'; y]``,
   ``X' = A X + B u'``, ``A = [[Am, 0], [Cm, 0]]``, ``B = [Bm; 0]``, ``y = C X``, ``C = [0, I]``.
   The integrators in A give integral action: a constant set point is tracked without
   steady-state error.
2. **Laguerre parameterisation** of ``u'`` over the horizon, one network (p_k, N_k) per input
   (`rovlab.control.mpc.laguerre`).
3. **Exponential data weighting and prescribed degree of stability** (ch. 8; 4e(5)): the cost
   ``int_0^Tp exp(-2 alpha tau) (...) dtau`` equals the unweighted cost of ``(A - alpha I, B)``,
   and Q is replaced by ``Q_alpha = Q + 2 (alpha + beta) P_beta`` with P_beta the stabilising
   CARE solution of ``(A + beta I, B, Q, R)``.  Then P_beta also solves the CARE of
   ``(A - alpha I, B, Q_alpha, R)``, so for a long horizon the MPC tends to the LQR gain
   ``R^-1 B^T P_beta``, whose closed loop ``A - B K`` has every eigenvalue left of ``-beta``.
4. **Cost matrices** Omega and Psi, evaluated exactly (Van Loan block exponential with interval
   doubling; `rovlab.control.mpc.laguerre.laguerre_cost_matrices`), not by ``cmpc.m``'s Riemann sum.
5. **Constraints** (ch. 7; 4e(6)) on the amplitude and the rate of u at the instants
   ``constraint_times``, solved each sample by DAQP (or Hildreth).
6. **Observer** (4e(8)) for X with the dual-LQR gain ``K_ob = lqr(A^T, C^T, Q1, R1)^T``.

Decisions made here (documented because the papers do not fix them):

* *Predicted control under exponential weighting.*  The Laguerre expansion is of
  ``exp(-alpha tau) u'(tau)`` (the variable of the weighted problem), so the actual predicted
  rate is ``u'(tau) = exp(alpha tau) L(tau)^T eta`` and the predicted amplitude
  ``u(t_i + tau) = u(t_i - dt) + [L(0)^T dt + int_0^tau exp(alpha s) L(s)^T ds] eta``.  With
  ``alpha = 0`` these are exactly the rows of Wang's ``Mder.m`` and ``Mucon.m``
  (``(L(tau)^T - L(0)^T) A_p^-T + L(0)^T dt``); with ``alpha > 0`` ``Mucon.m`` would constrain
  the weighted variable instead of the control.
* *Observer discretisation.*  ``observer="zoh"`` (default) integrates the continuous observer
  ``X^' = A X^ + B u' + K_ob (y - C X^)`` exactly over one sample with ``u'`` (the last applied
  rate) and ``y`` (the new measurement) held; ``observer="euler"`` is the forward-Euler update of
  Wang's scripts (``X^ += (A X^ + K_ob (y - C X^)) dt + B u' dt``), which diverges when
  ``dt`` is long for the observer poles (the design then raises `DesignError`).  The first
  sample after `LaguerreMPC.reset` starts the estimate at ``X^ = [0; y]`` (plant at rest).
* *Infeasible constraints* never raise during a run.  With ``soften=True`` the QP is solved again
  with every constraint softened (DAQP soft constraints, slack penalised with weight
  ``1/rho_soft``, default 1e6; Hildreth: its compromise after ``kmax`` sweeps), status
  ``"softened"``.  With ``soften=False``, or if that also fails, the best available command
  (DAQP: the unconstrained optimum; Hildreth: its compromise) is clipped, rate first, then
  amplitude, status ``"infeasible-fallback"``.  Both count in
  ``infeasible_count_``.  In every case the applied rate is clipped to ``[dumin, dumax]`` and
  then the command to ``[umin, umax]`` (an actuator cannot exceed its range; the amplitude wins,
  so only a start outside the box, ``reset(u0)``, can break the rate bound), and ``last_udot_``
  is the rate actually applied.
* *No condition on p.*  Wang's Sylvester form of the prediction needs ``-p_k`` not to be an
  eigenvalue of ``A - alpha I`` (ALGORITHMS 4e(3)); since Omega, Psi, the set-point weights and
  `LaguerreMPC.predict` all come from the exponential of the joint plant + network system, the
  design needs no such condition (``p_k`` equal to a plant pole, or to alpha, is a common
  choice).  `rovlab.control.mpc.laguerre.laguerre_prediction`, the Sylvester form itself, raises
  `DesignError` naming ``p`` there.
* Default ``constraint_times``: ``(0, min(Tp, 1 / max(p)))`` -- the next sample and one later
  instant, as paper 000 does (its value is lost); ``1 / p`` is where the first Laguerre function
  has decayed to ``1/e``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg as sla

from rovlab.control.mpc.laguerre import (
    _input_weights,
    _joint_system,
    laguerre_cost_matrices,
    laguerre_integral,
    laguerre_functions,
    laguerre_network,
)
from rovlab.control.base import Design
from rovlab.control.mpc.qp import DaqpWorkspace, hildreth_dual
from rovlab.errors import DesignError, InputError

__all__ = ["LaguerreMPCDesign", "LaguerreMPC", "augmented_model", "STATUSES"]

log = logging.getLogger("rovlab")

#: values of `LaguerreMPC.last_status_`
STATUSES = ("optimal", "softened", "infeasible-fallback")


def augmented_model(Am, Bm, Cm):
    """The model in the control derivative (Wang 2009 ch. 6; ALGORITHMS 4e(1)).

    Parameters
    ----------
    Am : (n, n), Bm : (n, m), Cm : (q, n)

    Returns
    -------
    A : (n+q, n+q) ``[[Am, 0], [Cm, 0]]``
    B : (n+q, m) ``[Bm; 0]``
    C : (q, n+q) ``[0, I]``
    """
    Am = np.atleast_2d(np.asarray(Am, float))
    n = Am.shape[0]
    Bm = np.asarray(Bm, float).reshape(n, -1)
    Cm = np.asarray(Cm, float).reshape(-1, n)
    q = Cm.shape[0]
    A = np.zeros((n + q, n + q))
    A[:n, :n] = Am
    A[n:, :n] = Cm
    B = np.vstack([Bm, np.zeros((q, Bm.shape[1]))])
    C = np.hstack([np.zeros((q, n)), np.eye(q)])
    return A, B, C


def _plant_matrices(plant):
    try:
        import control
    except ImportError:  # pragma: no cover
        control = None
    if control is not None and isinstance(plant, control.StateSpace):
        if plant.dt not in (0, None):
            raise InputError(f"plant: a discrete-time StateSpace (dt = {plant.dt}) was given; the "
                             "Laguerre MPC of Wang ch. 6-8 needs the continuous-time model")
        A, B, C, D = (np.asarray(plant.A, float), np.asarray(plant.B, float),
                      np.asarray(plant.C, float), np.asarray(plant.D, float))
    elif isinstance(plant, (tuple, list)) and len(plant) in (3, 4):
        A = np.atleast_2d(np.asarray(plant[0], float))
        n = A.shape[0]
        if A.shape != (n, n):
            raise InputError(f"plant: A has shape {A.shape}; it must be square")
        try:
            B = np.asarray(plant[1], float).reshape(n, -1)
            C = np.asarray(plant[2], float).reshape(-1, n)
        except ValueError:
            raise InputError("plant: B must have as many rows, and C as many columns, as A") from None
        D = (np.zeros((C.shape[0], B.shape[1])) if len(plant) == 3
             else np.asarray(plant[3], float).reshape(C.shape[0], B.shape[1]))
    else:
        raise InputError("plant: give a continuous python-control StateSpace or a tuple (A, B, C)")
    if np.any(D != 0):
        raise InputError("plant: D must be zero (the augmented model of Wang ch. 6 assumes a strictly "
                         "proper plant)")
    for name, M in (("A", A), ("B", B), ("C", C)):
        if not np.all(np.isfinite(M)):
            raise InputError(f"plant: {name} has non-finite entries")
    return A, B, C


def _bounds(lo, hi, m, name_lo, name_hi):
    def vec(v, name, default):
        if v is None:
            return np.full(m, default)
        a = np.asarray(v, float)
        if a.ndim == 0:
            a = np.full(m, float(a))
        a = a.reshape(-1)
        if a.size != m:
            raise InputError(f"{name}: {a.size} values for {m} inputs")
        if np.any(np.isnan(a)):
            raise InputError(f"{name}: NaN bound (use None or +-inf for no bound)")
        return a
    lo = vec(lo, name_lo, -np.inf)
    hi = vec(hi, name_hi, np.inf)
    bad = np.nonzero(lo > hi)[0]
    if bad.size:
        k = int(bad[0])
        raise InputError(f"{name_lo}[{k}] = {lo[k]} > {name_hi}[{k}] = {hi[k]}: empty range")
    return lo, hi


def _weight_matrix(W, n, name):
    Wa = np.asarray(W, float)
    if Wa.ndim == 0:
        Wa = float(Wa) * np.eye(n)
    elif Wa.ndim == 1 and Wa.size == n:
        Wa = np.diag(Wa)
    if Wa.shape != (n, n):
        raise InputError(f"{name}: shape {Wa.shape}, expected ({n}, {n})")
    if not np.all(np.isfinite(Wa)):
        raise InputError(f"{name}: non-finite entries")
    Wa = 0.5 * (Wa + Wa.T)
    return Wa


@dataclass
class LaguerreMPCDesign(Design):
    """Design of a continuous-time Laguerre MPC (Wang 2009 ch. 6-8; ALGORITHMS.md 4e).

    Every parameter is a keyword; nothing is computed until `design`.

    Parameters
    ----------
    p : float or sequence of float
        Laguerre time-scaling pole per input (> 0); a scalar applies to every input.  Roughly the
        decay rate of the optimal control derivative (the closed-loop bandwidth).
    N : int or sequence of int
        Laguerre terms per input (>= 1).
    Tp : float
        Prediction horizon (s), > 0.
    alpha : float
        Exponential data weighting ``exp(-2 alpha tau)`` (>= 0, ch. 8).
    beta : float
        Prescribed degree of stability (>= 0): the long-horizon closed loop has every eigenvalue
        left of ``-beta``.
    Q : None or (n+q, n+q) array_like
        Weight on the augmented state ``[xm'; y]``; None means ``C^T C`` (output error only).
    R : float or sequence
        Weight per input on the control derivative (> 0).
    umin, umax, dumin, dumax : None, float or sequence
        Amplitude and rate bounds per input; None or +-inf means none.
    constraint_times : None or sequence of float
        Future instants tau >= 0 at which amplitude and rate bounds are imposed; None means
        ``(0, min(Tp, 1 / max(p)))`` (see the module docstring).
    observer_weights : None or (Q1, R1)
        Dual-LQR observer weights (scalars mean multiples of I); None means Wang's ``(I, 0.2 I)``.
    observer : "zoh" | "euler"
        Discretisation of the observer at ``dt`` (module docstring).
    dt : float
        Controller sample time (s); ``u(t_i) = u(t_i - dt) + u'(t_i) dt``.
    qp : "daqp" | "hildreth"
        QP backend of the constrained step.
    soften : bool
        On infeasible constraints: soften them (True) or clip the unconstrained command (False).
    reference_dt : None or float
        Time grid of a set-point trajectory passed to `LaguerreMPC.step` (default ``dt``).
    qp_options : None or dict
        Backend settings: DAQP's (``primal_tol``, ``iter_limit``, ``rho_soft`` ...) or, for
        Hildreth, ``kmax`` (default 38, as Wang) and ``tol`` (1e-8).

    Attributes (after `design`)
    ---------------------------
    A_aug_, B_aug_, C_aug_ : augmented model.
    Q_, R_ : weights used (Q on the augmented state; R as the (m,) per-input vector).
    P_beta_ : CARE solution of ``(A + beta I, B, Q, R)`` (None if alpha = beta = 0 and the CARE
        has no stabilising solution).
    Q_alpha_, A_alpha_ : the modified weight and ``A - alpha I`` the cost matrices use.
    Omega_, Psi_ : cost matrices (4e(4)).
    K_mpc_ : ``L0^T Omega^-1 Psi``, unconstrained state feedback ``u' = -K_mpc (X^ - X_sp)``.
    K_lqr_ : ``R^-1 B^T P_beta`` (the gain K_mpc tends to), or None.
    closed_loop_poles_ : eigenvalues of ``A - B K_mpc`` (unconstrained, augmented).
    stable_ : bool, all closed_loop_poles_ in the open left half plane.
    K_ob_, observer_poles_ : observer gain and the eigenvalues of ``A - K_ob C``.
    constraint_times_ : the instants actually used.
    M_ : constraint matrix over eta (rows: for each instant, amplitude rows of the bounded
        inputs, then rate rows).
    """

    p: float | Sequence[float] = 1.0
    N: int | Sequence[int] = 4
    Tp: float = 5.0
    alpha: float = 0.0
    beta: float = 0.0
    Q: np.ndarray | None = None
    R: float | Sequence[float] = 1.0
    umin: float | Sequence[float] | None = None
    umax: float | Sequence[float] | None = None
    dumin: float | Sequence[float] | None = None
    dumax: float | Sequence[float] | None = None
    constraint_times: Sequence[float] | None = None
    observer_weights: tuple | None = None
    observer: str = "zoh"
    dt: float = 0.01
    qp: str = "daqp"
    soften: bool = True
    reference_dt: float | None = None
    qp_options: dict | None = None

    def design(self, plant) -> "LaguerreMPCDesign":
        """Design the MPC for ``plant``; returns self, the controller in ``controller_``.

        Parameters
        ----------
        plant : control.StateSpace (continuous) or tuple (A, B, C[, D=0])

        Returns
        -------
        self, with ``controller_`` the `LaguerreMPC`

        Raises
        ------
        InputError
            A parameter out of range or of the wrong shape (the message names it).
        DesignError
            The CARE for P_beta has no stabilising solution (``(A + beta I, B)`` not stabilisable or
            ``(Q, A + beta I)`` not detectable), the observer CARE fails (``(A, C)`` not
            detectable), or the Euler observer is unstable at ``dt``.
        """
        Am, Bm, Cm = _plant_matrices(plant)
        A, B, C = augmented_model(Am, Bm, Cm)
        n, m = B.shape
        q = C.shape[0]
        # ---- scalar parameters
        for name in ("Tp", "dt"):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v) or v <= 0:
                raise InputError(f"{name} = {v!r}: must be a finite number > 0")
        for name in ("alpha", "beta"):
            v = getattr(self, name)
            if not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v) or v < 0:
                raise InputError(f"{name} = {v!r}: must be a finite number >= 0")
        Tp, dt, alpha, beta = float(self.Tp), float(self.dt), float(self.alpha), float(self.beta)
        if self.qp not in ("daqp", "hildreth"):
            raise InputError(f"qp = {self.qp!r}: choose 'daqp' or 'hildreth'")
        if self.observer not in ("zoh", "euler"):
            raise InputError(f"observer = {self.observer!r}: choose 'zoh' or 'euler'")
        ref_dt = dt if self.reference_dt is None else self.reference_dt
        if not np.isfinite(ref_dt) or ref_dt <= 0:
            raise InputError(f"reference_dt = {self.reference_dt!r}: must be > 0")
        A_blk, L0_blk, p_list, N_list = laguerre_network(self.p, self.N, m)
        r = _input_weights(self.R, m, "R")
        if np.any(r <= 0):
            raise InputError(f"R = {r.tolist()}: every input weight must be > 0 "
                             "(Omega must be positive definite)")
        Rm = np.diag(r)
        if self.Q is None:
            Q = C.T @ C
        else:
            Q = _weight_matrix(self.Q, n, "Q")
            if np.min(np.linalg.eigvalsh(Q)) < -1e-10 * max(1.0, np.abs(Q).max()):
                raise InputError("Q: must be positive semidefinite")
        umin, umax = _bounds(self.umin, self.umax, m, "umin", "umax")
        dumin, dumax = _bounds(self.dumin, self.dumax, m, "dumin", "dumax")
        if self.constraint_times is None:
            ctimes = (0.0, min(Tp, 1.0 / max(p_list)))
        else:
            ctimes = tuple(float(t) for t in np.atleast_1d(np.asarray(self.constraint_times, float)))
            if not ctimes or any(not np.isfinite(t) or t < 0 for t in ctimes):
                raise InputError(f"constraint_times = {self.constraint_times!r}: give one or more "
                                 "finite instants tau >= 0")
        Q1, R1 = (None, None) if self.observer_weights is None else tuple(self.observer_weights)
        Q1 = np.eye(n) if Q1 is None else _weight_matrix(Q1, n, "observer_weights Q1")
        R1 = 0.2 * np.eye(q) if R1 is None else _weight_matrix(R1, q, "observer_weights R1")
        if np.min(np.linalg.eigvalsh(R1)) <= 0:
            raise InputError("observer_weights R1: must be positive definite")
        opts = dict(self.qp_options or {})

        # ---- exponential weighting and prescribed degree of stability (ch. 8; 4e(5))
        P_beta = None
        try:
            P_beta = sla.solve_continuous_are(A + beta * np.eye(n), B, Q, Rm)
        except (np.linalg.LinAlgError, ValueError):
            P_beta = None
        if P_beta is not None and (not np.all(np.isfinite(P_beta)) or np.max(np.linalg.eigvals(
                A + beta * np.eye(n) - B @ ((B.T @ P_beta) / r[:, None])).real) >= 0):
            P_beta = None
        if P_beta is None and alpha + beta > 0:
            raise DesignError(
                f"no stabilising solution of the CARE of (A + beta I, B, Q, R) with beta = {beta}: "
                "(A + beta I, B) is not stabilisable or (Q, A + beta I) not detectable; the modified "
                "weight Q_alpha = Q + 2 (alpha + beta) P_beta needs it (lower beta, or check that the "
                "plant has no transmission zero at s = -beta and that Q sees every integrator)")
        Q_alpha = Q if P_beta is None else Q + 2.0 * (alpha + beta) * P_beta
        Q_alpha = 0.5 * (Q_alpha + Q_alpha.T)
        # No condition on p here: Omega and Psi come from the joint exponential, which, unlike
        # Wang's Sylvester form, stays valid when -p_k is an eigenvalue of A - alpha I.
        A_alpha = A - alpha * np.eye(n)

        # ---- cost matrices and unconstrained gain (ch. 6; 4e(4))
        Omega, Psi = laguerre_cost_matrices(A_alpha, B, Q_alpha, p_list, N_list, Tp, r)
        try:
            cho = sla.cho_factor(Omega)
        except np.linalg.LinAlgError:
            raise DesignError("Omega is not positive definite (numerically); reduce N or Tp, or "
                              "increase R or alpha") from None
        Oinv = sla.cho_solve(cho, np.eye(len(Omega)))
        Oinv = 0.5 * (Oinv + Oinv.T)
        K_mpc = L0_blk.T @ Oinv @ Psi
        cl = np.linalg.eigvals(A - B @ K_mpc)
        stable = bool(np.max(cl.real) < 0)
        if not stable:
            log.warning("LaguerreMPC: the unconstrained closed loop is unstable (max Re = %.3g); "
                        "increase Tp, N or beta", float(np.max(cl.real)))

        # ---- observer (4e(8))
        try:
            Pob = sla.solve_continuous_are(A.T, C.T, Q1, R1)
        except (np.linalg.LinAlgError, ValueError):
            Pob = None
        if Pob is None or not np.all(np.isfinite(Pob)):
            raise DesignError("observer: the dual CARE (A^T, C^T, Q1, R1) has no stabilising solution; "
                              "(A, C) of the augmented model is not detectable (is (Am, Cm) observable?)")
        K_ob = Pob @ C.T @ np.linalg.inv(R1)
        Ao = A - K_ob @ C
        ob_poles = np.linalg.eigvals(Ao)
        if self.observer == "zoh":
            Eo = np.zeros((n + m + q, n + m + q))
            Eo[:n, :n] = Ao
            Eo[:n, n:n + m] = B
            Eo[:n, n + m:] = K_ob
            E = sla.expm(Eo * dt)
            Phi_o, G_u, G_y = E[:n, :n], E[:n, n:n + m], E[:n, n + m:]
        else:
            Phi_o, G_u, G_y = np.eye(n) + Ao * dt, B * dt, K_ob * dt
            rho = np.max(np.abs(np.linalg.eigvals(Phi_o)))
            if rho >= 1.0:
                raise DesignError(
                    f"observer = 'euler': the Euler update at dt = {dt} is unstable (spectral radius "
                    f"{rho:.4g} >= 1 for observer poles up to |{np.max(np.abs(ob_poles)):.4g}| rad/s); "
                    "use observer = 'zoh' or a smaller dt")

        # ---- constraints (ch. 7; 4e(6))
        amp_in = np.nonzero(np.isfinite(umin) | np.isfinite(umax))[0]
        rate_in = np.nonzero(np.isfinite(dumin) | np.isfinite(dumax))[0]
        rows, lo0, hi0, sel_rows = [], [], [], []
        offs = np.concatenate([[0], np.cumsum(N_list)])
        for tau in ctimes:
            amp = np.zeros((m, offs[-1]))
            rate = np.zeros((m, offs[-1]))
            for k in range(m):
                sl = slice(offs[k], offs[k + 1])
                Lk = laguerre_functions(p_list[k], N_list[k], tau)[0]
                amp[k, sl] = (laguerre_integral(p_list[k], N_list[k], tau, alpha)[0]
                                + np.sqrt(2.0 * p_list[k]) * dt)
                rate[k, sl] = np.exp(alpha * tau) * Lk
            for k in amp_in:
                rows.append(amp[k])
                lo0.append(umin[k])
                hi0.append(umax[k])
                sel_rows.append(k)
            for k in rate_in:
                rows.append(rate[k])
                lo0.append(dumin[k])
                hi0.append(dumax[k])
                sel_rows.append(-1)
        nt = offs[-1]
        M = np.array(rows, float).reshape(-1, nt)
        lo0 = np.array(lo0, float)
        hi0 = np.array(hi0, float)
        Sel = np.zeros((len(rows), m))
        for i, k in enumerate(sel_rows):
            if k >= 0:
                Sel[i, k] = 1.0

        # ---- set-point trajectory weights over the horizon
        S = _reference_weights(A_alpha, B, L0_blk, A_blk, Q_alpha, C, alpha, Tp, ref_dt)

        self.A_aug_, self.B_aug_, self.C_aug_ = A, B, C
        self.Q_, self.R_ = Q, r
        self.P_beta_, self.Q_alpha_, self.A_alpha_ = P_beta, Q_alpha, A_alpha
        self.Omega_, self.Psi_, self.K_mpc_ = Omega, Psi, K_mpc
        self.K_lqr_ = None if P_beta is None else (B.T @ P_beta) / r[:, None]
        self.closed_loop_poles_, self.stable_ = cl, stable
        self.K_ob_, self.observer_poles_ = K_ob, ob_poles
        self.constraint_times_ = ctimes
        self.M_ = M
        self.p_, self.N_ = tuple(p_list), tuple(N_list)
        self.controller_ = LaguerreMPC(
            design=self, A=A, B=B, C=C, A_alpha=A_alpha, L0T=L0_blk.T.copy(), A_blk=A_blk,
            Omega=Omega, Omega_inv=Oinv, Psi=Psi, K_mpc=K_mpc, K_ob=K_ob,
            Phi_o=Phi_o, G_u=G_u, G_y=G_y, M=M, lo0=lo0, hi0=hi0, Sel=Sel,
            umin=umin, umax=umax, dumin=dumin, dumax=dumax, dt=dt, alpha=alpha,
            S_ref=S, reference_dt=ref_dt, qp=self.qp, soften=bool(self.soften), qp_options=opts,
            p=tuple(p_list), N=tuple(N_list))
        return self


def _reference_weights(A_alpha, B, L0_blk, A_blk, Q_alpha, C, alpha, Tp, h):
    """Per-interval weights of a set-point trajectory: ``S_j`` with
    ``Gamma = sum_j S_j r_j = int_0^Tp exp(-alpha tau) phi_alpha(tau) Q_alpha C^T r(tau) dtau``
    for ``r`` held on ``[j h, (j+1) h)`` (the last interval ends at Tp).

    The weighted error ``exp(-alpha tau) (X - X_sp)`` has the prediction of ``(A - alpha I, B)``
    minus ``exp(-alpha tau) X_sp``, hence the factor (ch. 8).  Each interval integral is a block of
    ``int expm((F - alpha I) s) ds`` of the joint system, propagated exactly from interval to
    interval.
    """
    n = A_alpha.shape[0]
    F = _joint_system(A_alpha, B, L0_blk, A_blk) - alpha * np.eye(n + len(A_blk))
    K = F.shape[0]
    n_int = max(1, int(np.ceil(Tp / h - 1e-9)))
    edges = np.minimum(np.arange(n_int + 1) * h, Tp)
    edges[-1] = Tp
    Wy = Q_alpha @ C.T  # (n, q): Q_alpha [0; I]

    def integ(length):
        Mx = np.zeros((2 * K, 2 * K))
        Mx[:K, :K] = F
        Mx[:K, K:] = np.eye(K)
        E = sla.expm(Mx * length)
        return E[:K, :K], E[:K, K:]

    Eh, Ih = integ(h)
    out = []
    Phi = np.eye(K)
    for j in range(len(edges) - 1):
        length = edges[j + 1] - edges[j]
        I_int = Ih if abs(length - h) <= 1e-12 * h else integ(length)[1]
        blk = (Phi @ I_int)[:n, n:]  # int exp(-alpha tau) phi_alpha^T dtau over the interval
        out.append(blk.T @ Wy)
        Phi = Phi @ Eh
    return np.array(out)


def apply_bounds(mpc, udot, u_prev):
    """``(u, u')``: the rate ``u'`` of the law clipped at ``mpc``'s rate bounds, ``u = u_prev +
    u' dt`` clipped at its amplitude bounds (and ``u'`` the rate that then applies).
    Elementwise, so ``mpc`` may be a `LaguerreMPC` or a stack of them with stacked bounds
    (`rovlab.control.mpc.batch`): it needs ``dt``, ``dumin``, ``dumax``, ``umin``, ``umax``,
    ``_has_rate`` and ``_has_amp``."""
    if mpc._has_rate:
        # the rate bound is an actuator limit: enforced on whatever the law produced (a softened
        # QP, an optimum accepted within the QP tolerance, constraint instants without tau = 0);
        # a no-op whenever the QP's own rows held
        udot = np.minimum(np.maximum(udot, mpc.dumin), mpc.dumax)
    u = u_prev + udot * mpc.dt
    if mpc._has_amp:
        u = np.minimum(np.maximum(u, mpc.umin), mpc.umax)
        # amplitude wins over rate: only from a u_prev outside the box (reset(u0) beyond it) can
        # this clip make the applied rate exceed its bound (documented above)
        udot = (u - u_prev) / mpc.dt
    return u, udot


class LaguerreMPC:
    """The sampled Laguerre MPC produced by `LaguerreMPCDesign.design`.

    ``step(t, y, r)`` at every ``dt``: observer update with the new measurement, QP for the
    Laguerre coefficients eta under the amplitude and rate constraints, ``u = u_prev + u' dt``.

    Attributes
    ----------
    xhat_ : (n+q,) current estimate of the augmented state ``[xm'; y]``.
    u_ : (m,) last applied command.
    last_udot_ : (m,) last applied control rate.
    last_eta_ : (sum N,) last Laguerre coefficients.
    last_status_ : "optimal" | "softened" | "infeasible-fallback"
    last_qp_solved_ : bool, the unconstrained optimum violated a constraint and the QP ran.
    infeasible_count_ : int, steps whose hard constraints could not be met since `reset`.
    n_steps_ : int, steps since `reset`.
    """

    name = "laguerre-mpc"

    def __init__(self, *, design, A, B, C, A_alpha, L0T, A_blk, Omega, Omega_inv, Psi, K_mpc, K_ob,
                 Phi_o, G_u, G_y, M, lo0, hi0, Sel, umin, umax, dumin, dumax, dt, alpha, S_ref,
                 reference_dt, qp, soften, qp_options, p, N):
        self.design = design
        self.A, self.B, self.C, self.A_alpha = A, B, C, A_alpha
        self.L0T, self.A_blk = L0T, A_blk
        self.Omega, self.Omega_inv, self.Psi, self.K_mpc, self.K_ob = Omega, Omega_inv, Psi, K_mpc, K_ob
        self.n_x, self.n_u, self.n_y = A.shape[0], B.shape[1], C.shape[0]
        self._Phi_o, self._G_u, self._G_y = Phi_o, G_u, G_y
        self.M, self._lo0, self._hi0, self._Sel = M, lo0, hi0, Sel
        self.umin, self.umax, self.dumin, self.dumax = umin, umax, dumin, dumax
        self.dt, self.alpha, self.p, self.N = dt, alpha, p, N
        self.S_ref = S_ref
        self._S_tail = np.ascontiguousarray(np.cumsum(S_ref[::-1], axis=0)[::-1])
        self.reference_dt = reference_dt
        self.qp, self.soften, self.qp_options = qp, soften, dict(qp_options)
        ny = self.n_y
        # Psi X_sp for X_sp = [0; r]: X_sp is an equilibrium of A (A [0; r] = 0), so a constant
        # set point enters only through these columns (4e(4)).
        self._Psi_r = np.ascontiguousarray(Psi[:, self.n_x - ny:])
        self._Psi = np.ascontiguousarray(Psi)
        self._neg_Oinv = np.ascontiguousarray(-Omega_inv)
        self._has_amp = bool(np.any(np.isfinite(umin)) or np.any(np.isfinite(umax)))
        self._has_rate = bool(np.any(np.isfinite(dumin)) or np.any(np.isfinite(dumax)))
        self._nc = M.shape[0]
        bounds = np.concatenate([lo0[np.isfinite(lo0)], hi0[np.isfinite(hi0)]])
        # the unconstrained optimum counts as feasible within the QP's own primal tolerance
        ptol = float(self.qp_options.get("primal_tol", 1e-6)) if qp == "daqp" else 1e-6
        self._feas_tol = ptol * max(1.0, float(np.max(np.abs(bounds), initial=0.0)))
        self._ws = self._ws_soft = None
        if self._nc:
            if qp == "daqp":
                o = {k: v for k, v in self.qp_options.items()}
                self._ws = DaqpWorkspace(Omega, M, hi0, lo0, soft=False, **o)
                if soften:
                    self._ws_soft = DaqpWorkspace(Omega, M, hi0, lo0, soft=True, **o)
            else:
                unknown = set(self.qp_options) - {"kmax", "tol"}
                if unknown:
                    raise InputError(f"qp_options {sorted(unknown)}: Hildreth takes only 'kmax' and 'tol'")
                self._kmax = int(self.qp_options.get("kmax", 38))
                self._htol = float(self.qp_options.get("tol", 1e-8))
                # One-sided rows for Hildreth: M eta <= hi (finite) and -M eta <= -lo (finite)
                iu = np.nonzero(np.isfinite(hi0))[0]
                il = np.nonzero(np.isfinite(lo0))[0]
                self._h_iu, self._h_il = iu, il
                Mh = np.vstack([M[iu], -M[il]])
                self._h_OMT = np.ascontiguousarray(Omega_inv @ Mh.T)
                self._h_H = np.ascontiguousarray(Mh @ self._h_OMT)
                self._h_M = Mh
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, u0=None) -> None:
        """Forget the estimate and the command history; the next `step` starts afresh.

        Parameters
        ----------
        u0 : (m,) optional
            Command assumed applied before the first step (default zeros).
        """
        self.u_ = np.zeros(self.n_u) if u0 is None else np.asarray(u0, float).reshape(self.n_u).copy()
        self.xhat_ = None
        self.last_udot_ = np.zeros(self.n_u)
        self.last_eta_ = np.zeros(self.Omega.shape[0])
        self.last_status_ = "optimal"
        self.last_qp_solved_ = False
        self.infeasible_count_ = 0
        self.n_steps_ = 0
        for ws in (self._ws, self._ws_soft):
            if ws is not None:
                ws.reset()

    # ------------------------------------------------------------------ law
    def _reference_term(self, r):
        r = np.asarray(r, float)
        if r.ndim == 1:
            if r.size != self.n_y:
                raise InputError(f"LaguerreMPC.step: r has {r.size} entries for {self.n_y} outputs")
            return self._Psi_r @ r, r
        if r.ndim != 2 or r.shape[1] != self.n_y or r.shape[0] < 1:
            raise InputError(f"LaguerreMPC.step: r of shape {r.shape}; give ({self.n_y},) or "
                             f"(n_future, {self.n_y})")
        k = min(r.shape[0], self.S_ref.shape[0])
        g = self._S_tail[k - 1] @ r[k - 1]
        if k > 1:
            g = g + np.tensordot(self.S_ref[:k - 1], r[:k - 1], axes=([0, 2], [0, 1]))
        return g, r[0]

    def step(self, t: float, y, r) -> np.ndarray:
        """One sample of the MPC law.

        Parameters
        ----------
        t : float
            Time (s); not used by the law, which assumes calls every ``dt``.
        y : (q,) plant output measured at t.
        r : (q,) set point, or (n_future, q) a set-point trajectory: row j holds on
            ``[t + j reference_dt, t + (j+1) reference_dt)``, the last row to the end of the horizon
            (rows beyond the horizon are ignored).

        Returns
        -------
        u : (m,) command to hold until the next sample.
        """
        y = np.asarray(y, float)
        if self.xhat_ is None:
            if y.shape != (self.n_y,):
                raise InputError(f"LaguerreMPC.step: y has shape {y.shape}, expected ({self.n_y},)")
            xhat = np.zeros(self.n_x)
            xhat[self.n_x - self.n_y:] = y
        else:
            xhat = self._Phi_o @ self.xhat_ + self._G_u @ self.last_udot_ + self._G_y @ y
        self.xhat_ = xhat
        g, _ = self._reference_term(r)
        f = self._Psi @ xhat - g
        eta = self._neg_Oinv @ f
        u_prev = self.u_
        status = "optimal"
        solved = False
        if self._nc:
            shift = self._Sel @ u_prev
            lo = self._lo0 - shift
            hi = self._hi0 - shift
            Me = self.M @ eta
            tol = self._feas_tol
            # ndarray.max is several times cheaper than np.any on these short vectors
            if (Me - hi).max() > tol or (lo - Me).max() > tol:
                solved = True
                eta, status = self._solve_qp(f, eta, lo, hi)
        u, udot = self.apply_bounds(self.L0T @ eta, u_prev)
        if status != "optimal":
            self.infeasible_count_ += 1
            log.debug("LaguerreMPC t=%.4g: constraints infeasible, %s", t, status)
        self.u_ = u
        self.last_udot_ = udot
        self.last_eta_ = eta
        self.last_status_ = status
        self.last_qp_solved_ = solved
        self.n_steps_ += 1
        return u.copy()

    def apply_bounds(self, udot, u_prev):
        """``(u, u')`` of the law's rate ``udot`` from ``u_prev`` (`apply_bounds`)."""
        return apply_bounds(self, udot, u_prev)

    def _solve_qp(self, f, eta_unc, lo, hi):
        tol = self._feas_tol
        if self.qp == "daqp":
            x, flag = self._ws.solve(f, hi, lo)
            if flag == 1:
                return x, "optimal"
            if self._ws_soft is not None:
                x, flag = self._ws_soft.solve(f, hi, lo)
                if flag in (1, 2):
                    return x, "softened"
            return eta_unc, "infeasible-fallback"
        gam = np.concatenate([hi[self._h_iu], -lo[self._h_il]])
        K = gam - self._h_M @ eta_unc
        lam = np.zeros(K.size)
        hildreth_dual(self._h_H, K, lam, self._kmax, self._htol)
        x = eta_unc - self._h_OMT @ lam
        Mx = self.M @ x
        if np.all(Mx <= hi + tol) and np.all(Mx >= lo - tol):
            return x, "optimal"
        return x, ("softened" if self.soften else "infeasible-fallback")

    # ------------------------------------------------------------------ inspection
    def predict(self, tau, xhat=None, eta=None):
        """Predicted augmented state and control rate over the horizon (ch. 6, 8).

        ``X(t_i + tau) = expm(A tau) X^ + exp(alpha tau) phi_alpha(tau)^T eta`` and
        ``u'(t_i + tau) = exp(alpha tau) L(tau)^T eta`` (module docstring), evaluated as
        ``expm((F_alpha + alpha I) tau) [X^; eta]`` of the joint plant + network system, which
        equals Wang's Sylvester form (`rovlab.control.mpc.laguerre.laguerre_prediction`) wherever
        that exists and needs no condition on p.

        Parameters
        ----------
        tau : array_like of float >= 0
        xhat, eta : default the last step's estimate and coefficients.

        Returns
        -------
        X : (len(tau), n+q)
        udot : (len(tau), m)
        """
        tau = np.atleast_1d(np.asarray(tau, float))
        if xhat is None:
            xhat = np.zeros(self.n_x) if self.xhat_ is None else self.xhat_
        eta = self.last_eta_ if eta is None else np.asarray(eta, float)
        F = _joint_system(self.A_alpha, self.B, self.L0T.T, self.A_blk) + self.alpha * np.eye(
            self.n_x + len(self.A_blk))
        s0 = np.concatenate([np.asarray(xhat, float), eta])
        S = np.array([sla.expm(F * t) @ s0 for t in tau])
        return S[:, :self.n_x], S[:, self.n_x:] @ self.L0T.T
