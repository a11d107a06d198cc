"""Robust analysis of the decentralized velocity MPC (paper 000, "Robust performance analysis").

Paper 000 analyses its MPC loop in the M-Delta framework with multiplicative input uncertainty
(its Fig. 10-13) and then linearises the ROV in a current of growing speed (Fig. 14).  The
weights it used, and most equations of that section, are lost in the print (ALGORITHMS.md,
"Robust analysis in paper 000 (M-Delta)"); this module computes the standard quantities of
Skogestad & Postlethwaite (2005), ch. 7-8, for rovlab's controller:

* the controller is the unconstrained MPC as an LTI system (`rovlab.control.mpc.lti_form`); loop
  analysis uses its feedback path, ``u = -K y`` (`feedback_part`);
* uncertainty: multiplicative at the plant input, ``G_p = G (I + W_I Delta_I)``, with
  ``Delta_I = diag(delta_1 .. delta_4)``, ``|delta_i(jw)| <= 1`` -- one independent relative
  error per thruster (S&P sec 7.4, 8.2);
* performance: ``||W_P S||_inf < 1`` (S&P sec 2.8);
* with ``S = (I + G K)^-1``, ``T_I = K G (I + K G)^-1`` (the input complementary sensitivity)
  and the interconnection (S&P sec 8.10-8.11)::

      N = [[-W_I T_I,  -W_I K S],
           [ W_P S G,   W_P S  ]],    Delta = diag(Delta_I, Delta_P), Delta_P full 4x4 complex,

  the four tests are NS: the loop's poles in the open left half-plane; NP: ``||W_P S||_inf < 1``
  (``N22``); RS: ``mu_{Delta_I}(W_I T_I) < 1`` for all w, which ``||W_I T_I||_inf < 1`` implies
  (small-gain theorem, S&P sec 8.5); RP: ``mu_Delta(N(jw)) < 1`` for all w (S&P sec 8.10).
  mu is SLICOT AB13MD's D-G upper bound (Fan, Tits & Doyle 1991) per frequency, as
  python-control's ``disk_margins`` uses it.

Choices made here where paper 000's values are lost (documented, see the functions):

* ``W_I``: S&P eq 7.38, ``r0 = 0.2`` (20 % static thrust error: the thrust curve's asymmetry and
  thrust loss of a propeller in a current), ``r_inf = 2`` (200 % at high frequency) and
  ``tau = 0.2 s``, the RRC ROV II's thruster time constant: the relative error reaches 100 % near
  ``1.13 / tau = 5.7 rad/s``, about the thruster bandwidth, above which the thrust lag, the
  motor's own dynamics and the MPC's sample-and-hold are not known well.
* ``W_P``: S&P eq 2.72, ``M = 2`` (|S| peak at most 2, 6 dB, S&P's usual choice),
  ``A = 1e-3`` (integral action) and ``w_B = 0.25 rad/s``: a velocity loop that rejects current
  and tether disturbances slower than a period of about 25 s, with a time constant of about 4 s.
* Plant states the velocity loop does not see (the positions x, y, z and, at hover, the heading)
  are removed by a minimal realisation (SLICOT TB01PD) before the analysis; the removed modes are
  reported.  In the current sweep x, y, z and psi are truncated (`current_plant`).

References
----------
S. Skogestad and I. Postlethwaite, *Multivariable Feedback Control: Analysis and Design*, 2nd
ed., Wiley, 2005: sec 2.8 (performance weight, eq 2.72), sec 7.4 (uncertainty weight, eq 7.38),
sec 8.5 (RS for unstructured uncertainty), sec 8.8-8.10 (mu, NS/NP/RS/RP), sec 8.11 (RP with
input uncertainty).
M. K. H. Fan, A. L. Tits and J. C. Doyle, "Robustness in the presence of mixed parametric
uncertainty and unmodeled dynamics", IEEE TAC 36, 1991 (the AB13MD bound).
Paper 000 (decentralized MPC of the RRC ROV), "Robust performance analysis", Fig. 10-14.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Sequence

import control
import numpy as np
import slycot

from rovlab.linear.lti import hinf_norm, is_stable, minimal_realization
from rovlab.linear.weights import diagonal_weight
from rovlab.control.mpc.lti_form import feedback_part, mpc_closed_loop
from rovlab.errors import DesignError, InputError

__all__ = [
    "input_uncertainty_weight", "performance_weight", "mu_upper_bound", "robust_analysis",
    "RobustAnalysis", "current_plant", "current_sweep", "CurrentSweep", "robust_study",
    "RobustStudy", "DEFAULT_OMEGA", "plant_rows",
]

log = logging.getLogger("rovlab")

#: rows of the six body velocities [u v w p q r] that the velocity MPC measures (u, v, w, r)
#: default analysis grid (rad/s): three decades either side of the loop's ~1 rad/s crossover
DEFAULT_OMEGA = np.logspace(-3, 3, 300)
_NU = ("u", "v", "w", "p", "q", "r")


# ---------------------------------------------------------------------------------------------
# weights
# ---------------------------------------------------------------------------------------------

def _number(name, value, *, allow_zero=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r} must be a number") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError(f"{name} = {value!r} must be finite and {'>= 0' if allow_zero else '> 0'}")
    return v


def _first_order(dc, hf, corner, name):
    """(hf s + dc corner) / (s + corner): |W(0)| = dc, |W(j inf)| = hf, pole at -corner."""
    return control.ss([[-corner]], [[corner]], [[dc - hf]], [[hf]], name=name,
                      inputs=["in"], outputs=["out"], states=[f"{name}_x"])


def input_uncertainty_weight(r0: float = 0.2, r_inf: float = 2.0, tau: float = 0.2,
                             n: int = 4) -> control.StateSpace:
    """Multiplicative input-uncertainty weight ``W_I = w_I I_n`` (S&P 2005 eq 7.38).

    ``w_I(s) = (tau s + r0) / ((tau / r_inf) s + 1)``: relative uncertainty ``r0`` at steady
    state, ``r_inf`` at high frequency, and 100 % at about ``1 / tau`` (exactly at
    ``sqrt((1 - r0^2) / (1 - r_inf^-2)) / tau`` when ``r0 < 1 < r_inf``).  Used as
    ``G_p = G (I + W_I Delta_I)`` (S&P sec 8.2, 8.5).

    Paper 000's weight is lost; the defaults are rovlab's choice (module docstring): 20 % static
    thrust error, 200 % at high frequency, 100 % near the thrusters' bandwidth
    (tau = 0.2 s, the RRC ROV II thruster time constant).

    Parameters
    ----------
    r0 : float
        Relative uncertainty at steady state, >= 0.
    r_inf : float
        Relative uncertainty at high frequency, > 0.
    tau : float
        Time constant (s), > 0.
    n : int
        Number of plant inputs (thrusters), >= 1.

    Returns
    -------
    control.StateSpace
        n x n diagonal, n states.

    Raises
    ------
    InputError
        A parameter out of range.
    """
    r0 = _number("input_uncertainty_weight: r0", r0, allow_zero=True)
    r_inf = _number("input_uncertainty_weight: r_inf", r_inf)
    tau = _number("input_uncertainty_weight: tau", tau)
    # in (hf s + dc a) / (s + a) form: hf = r_inf, dc = r0, a = r_inf / tau
    w = _first_order(r0, r_inf, r_inf / tau, "w_I")
    return diagonal_weight(w, n, name="W_I")


def performance_weight(M: float = 2.0, wB: float = 0.25, A: float = 1e-3,
                       n: int = 4) -> control.StateSpace:
    """Performance weight on the sensitivity, ``W_P = w_P I_n`` (S&P 2005 eq 2.72).

    ``w_P(s) = (s / M + wB) / (s + wB A)``: ``|S(jw)| < 1 / |w_P(jw)|`` asks for |S| below
    ``A`` at low frequency (``A`` small: integral action), a bandwidth of about ``wB`` and a
    peak of at most ``M`` at high frequency.

    Paper 000's weight is lost; defaults (module docstring): M = 2 (6 dB), A = 1e-3 and
    wB = 0.25 rad/s (time constant about 4 s).

    Parameters
    ----------
    M : float
        Allowed peak of |S|, > 0 (usually >= 1).
    wB : float
        Required bandwidth (rad/s), > 0.
    A : float
        Allowed steady-state |S|, > 0 (A = 0 would put the weight's pole on the imaginary axis,
        where the H-infinity norm of W_P S is not defined by AB13DD).
    n : int
        Number of outputs, >= 1.

    Returns
    -------
    control.StateSpace
        n x n diagonal, n states.

    Raises
    ------
    InputError
        A parameter out of range.
    """
    M = _number("performance_weight: M", M)
    wB = _number("performance_weight: wB", wB)
    A = _number("performance_weight: A", A)
    # (s/M + wB) / (s + wB A) = (hf s + dc a) / (s + a) with hf = 1/M, a = wB A, dc = 1/A
    w = _first_order(1.0 / A, 1.0 / M, wB * A, "w_P")
    return diagonal_weight(w, n, name="W_P")


def _weight_summary(W) -> dict:
    """|W(0)|, |W(j inf)| and the poles of a diagonal weight, JSON-ready."""
    dc = np.abs(np.diag(np.atleast_2d(_freq(W, np.array([0.0]))[0])))
    hf = np.abs(np.diag(np.atleast_2d(np.asarray(W.D, float))))
    poles = np.linalg.eigvals(W.A) if W.nstates else np.zeros(0)
    return {"gain_dc": dc.tolist(), "gain_hf": hf.tolist(),
            "poles": sorted(set(float(round(p.real, 12)) for p in poles))}


# ---------------------------------------------------------------------------------------------
# mu
# ---------------------------------------------------------------------------------------------

def _structure(nblock, itype, n, owner):
    nb = np.asarray(nblock, dtype=np.int64).reshape(-1)
    it = np.asarray(itype, dtype=np.int64).reshape(-1)
    if nb.size == 0 or nb.size != it.size:
        raise InputError(f"{owner}: nblock {nb.tolist()} and itype {it.tolist()} must be non-empty "
                         "and of equal length")
    if np.any(nb < 1) or int(nb.sum()) != n:
        raise InputError(f"{owner}: block sizes {nb.tolist()} must be >= 1 and sum to the matrix "
                         f"size {n}")
    if np.any((it != 1) & (it != 2)):
        raise InputError(f"{owner}: itype {it.tolist()}: 1 (real scalar) or 2 (complex) only")
    if np.any((it == 1) & (nb != 1)):
        raise InputError(f"{owner}: real blocks must be 1x1 (nblock {nb.tolist()}, itype "
                         f"{it.tolist()})")
    return nb, it


#: entries of N(jw) below this fraction of its largest are round-off for `mu_upper_bound`
MU_ROUNDOFF = 1e-10


def mu_upper_bound(M, nblock, itype):
    """Upper bound of the structured singular value mu_Delta(M) (SLICOT AB13MD).

    AB13MD minimises over the D-G scalings of Fan, Tits & Doyle (1991); for complex blocks the
    bound lies between the spectral radius and the largest singular value (S&P sec 8.8,
    ``rho(M) <= mu(M) <= sigma_max(M)``) and is exact for up to three complex full blocks.

    Parameters
    ----------
    M : (n, n) or (k, n, n) array_like, complex
        One matrix, or a stack (e.g. N(jw) over a frequency grid).
    nblock : sequence of int
        Block sizes of Delta, summing to n (``[1, 1, 1, 1, 4]`` for diagonal Delta_I and full
        Delta_P).
    itype : sequence of int
        Block types: 1 real scalar, 2 complex (real blocks must be 1x1).  AB13MD returns 0,
        not |M|, for a single real 1x1 block of a complex M (S&P: a real perturbation cannot
        make ``1 - delta M`` singular unless M is real).

    Returns
    -------
    float or (k,) ndarray

    Raises
    ------
    InputError
        Bad shapes or structure, non-finite M.
    DesignError
        AB13MD fails (the message gives its error).
    """
    Z = np.asarray(M, dtype=complex)
    single = Z.ndim == 2
    Z = Z[None] if single else Z
    if Z.ndim != 3 or Z.shape[1] != Z.shape[2]:
        raise InputError(f"mu_upper_bound: M of shape {np.shape(M)}; give (n, n) or (k, n, n)")
    if not np.all(np.isfinite(Z)):
        raise InputError("mu_upper_bound: M has non-finite entries")
    nb, it = _structure(nblock, itype, Z.shape[1], "mu_upper_bound")
    out = np.empty(Z.shape[0])
    for k, z in enumerate(Z):
        if not np.any(z):
            out[k] = 0.0  # AB13MD's scalings are undefined for M = 0; mu(0) = 0
            continue
        # entries at round-off relative to the largest (a loop whose channels are decoupled but
        # for 1e-16 terms) are zeroed: AB13MD's D-scaling iteration does not terminate on such a
        # nearly reducible matrix (it drives the scaling towards infinity), while exact zeros it
        # handles; mu moves by no more than the size of what is dropped
        z = np.where(np.abs(z) < MU_ROUNDOFF * np.abs(z).max(), 0.0, z)
        try:
            out[k] = slycot.ab13md(np.ascontiguousarray(z), nb, it)[0]
        except Exception as exc:  # slycot raises its own SlycotArithmeticError
            raise DesignError(f"mu_upper_bound: AB13MD failed on matrix {k}: {exc}") from None
    return float(out[0]) if single else out


# ---------------------------------------------------------------------------------------------
# frequency responses
# ---------------------------------------------------------------------------------------------

def _freq(sys, omega) -> np.ndarray:
    """sys(j w) as (len(w), p, m)."""
    H = np.asarray(sys(1j * np.asarray(omega, float), squeeze=False))
    return np.moveaxis(H, -1, 0)


def _loop_responses(Gj, Kj):
    """S, T, T_I, K S, S G at each frequency for u = -K y (S&P sec 3.2)."""
    n = Gj.shape[1]
    m = Gj.shape[2]
    I_out, I_in = np.eye(n), np.eye(m)
    S = np.linalg.inv(I_out + Gj @ Kj)
    S_I = np.linalg.inv(I_in + Kj @ Gj)
    return {"S": S, "T": I_out - S, "TI": I_in - S_I, "KS": Kj @ S, "SG": S @ Gj}


def _N(resp, WIj, WPj):
    """N(jw) of S&P sec 8.11 for multiplicative input uncertainty and W_P on S."""
    top = np.concatenate([-WIj @ resp["TI"], -WIj @ resp["KS"]], axis=2)
    bot = np.concatenate([WPj @ resp["SG"], WPj @ resp["S"]], axis=2)
    return np.concatenate([top, bot], axis=1)


def _svd(H):
    return np.linalg.svd(H, compute_uv=False)


def _ss_loop(G, K):
    """State-space S, T_I for the H-infinity norms (K in u = -K y)."""
    ny, nu = G.noutputs, G.ninputs
    L = control.series(K, G)
    LI = control.series(G, K)
    S = control.feedback(control.ss([], [], [], np.eye(ny)), L)
    TI = control.feedback(LI, control.ss([], [], [], np.eye(nu)))
    return S, TI


def _cplx_list(z):
    return [[float(v.real), float(v.imag)] for v in np.asarray(z, complex).ravel()]


def _clean(x):
    """JSON-ready: numpy to python, non-finite floats to None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def _removed_modes(full, reduced):
    """Eigenvalues of ``full`` without those of ``reduced`` (nearest-match removal)."""
    pf = list(np.linalg.eigvals(full)) if full.size else []
    for p in (np.linalg.eigvals(reduced) if reduced.size else []):
        if not pf:
            break
        k = int(np.argmin([abs(p - q) for q in pf]))
        pf.pop(k)
    return np.array(pf, complex)


def _check_weight(W, n, name, owner):
    if isinstance(W, control.TransferFunction):
        W = control.ss(W)
    if not isinstance(W, control.StateSpace) or not W.isctime():
        raise InputError(f"{owner}: {name} must be a continuous StateSpace or TransferFunction")
    if W.ninputs != n or W.noutputs != n:
        raise InputError(f"{owner}: {name} is {W.noutputs}x{W.ninputs}, expected {n}x{n}")
    if not is_stable(W):
        raise InputError(f"{owner}: {name} must be stable (its poles are in the H-infinity norms)")
    return W


def _check_controller(G, K_lti, owner):
    if not isinstance(G, control.StateSpace) or not G.isctime():
        raise InputError(f"{owner}: G must be a continuous python-control StateSpace")
    if not isinstance(K_lti, control.StateSpace) or not K_lti.isctime():
        raise InputError(f"{owner}: K_lti must be the continuous [y; r] -> u controller of "
                         "rovlab.control.mpc.lti_form")
    if K_lti.ninputs != 2 * G.noutputs or K_lti.noutputs != G.ninputs:
        raise InputError(f"{owner}: K_lti has {K_lti.ninputs} inputs and {K_lti.noutputs} outputs; "
                         f"for G ({G.noutputs} outputs, {G.ninputs} inputs) it needs "
                         f"{2 * G.noutputs} inputs [y; r] and {G.ninputs} outputs")
    if G.ninputs != G.noutputs:
        raise InputError(f"{owner}: the analysis needs a square plant (G is "
                         f"{G.noutputs}x{G.ninputs})")


# ---------------------------------------------------------------------------------------------
# robust analysis
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RobustAnalysis:
    """NS, NP, RS and RP of a loop with multiplicative input uncertainty (S&P 2005 ch. 8).

    Attributes
    ----------
    omega : (k,) grid (rad/s).
    sigma_S, sigma_T, sigma_TI, sigma_WPS, sigma_WITI : (k, n) singular values, descending.
    mu_RS : (k,) AB13MD bound of mu_{Delta_I}(W_I T_I) (diagonal Delta_I).
    mu_RP : (k,) AB13MD bound of mu_Delta(N) (Delta = diag(Delta_I, Delta_P)).
    nominal_stable : bool, NS.
    np_peak, np_peak_freq : ||W_P S||_inf (AB13DD) and its frequency; inf if not NS.
    rs_peak, rs_peak_freq : ||W_I T_I||_inf (AB13DD); inf if not NS.
    mu_rs_peak, mu_rs_peak_freq, rp_peak, rp_peak_freq : peaks of mu_RS and mu_RP over the grid,
        refined between grid points; inf if not NS.
    S_peak, T_peak, TI_peak : ||S||_inf, ||T||_inf, ||T_I||_inf (AB13DD); inf if not NS.
    nominal_performance, robust_stability, robust_stability_mu, robust_performance : bool
        NP (np_peak < 1), RS (rs_peak < 1: sufficient for any complex Delta_I, full or
        diagonal), RS (mu_rs_peak < 1: diagonal Delta_I), RP (rp_peak < 1); each also needs NS.
    closed_loop_poles : the loop's poles (S&P sec 4.7).
    transmission_zeros : invariant zeros of the minimal closed loop r -> y (paper 000 Fig. 13).
        Zeros that nearly coincide with poles mark modes almost uncontrollable from r: the
        observer-error modes, exactly uncontrollable on the design model (separation principle),
        nearly so on the coupled plant the decentralized blocks neglect.
    plant_zeros : transmission zeros of the (minimal) plant.
    removed_modes : plant poles dropped by the minimal realisation (the positions, ...).
    uncertainty : "complex" or "real" (the Delta_I scalars).
    weights : dict, summary of W_I and W_P.
    W_I_mag, W_P_mag : (k, n) magnitudes of the weights' diagonal entries on ``omega``.
    """

    omega: np.ndarray
    sigma_S: np.ndarray
    sigma_T: np.ndarray
    sigma_TI: np.ndarray
    sigma_WPS: np.ndarray
    sigma_WITI: np.ndarray
    mu_RS: np.ndarray
    mu_RP: np.ndarray
    nominal_stable: bool
    np_peak: float
    np_peak_freq: float
    rs_peak: float
    rs_peak_freq: float
    mu_rs_peak: float
    mu_rs_peak_freq: float
    rp_peak: float
    rp_peak_freq: float
    S_peak: float
    T_peak: float
    TI_peak: float
    closed_loop_poles: np.ndarray
    transmission_zeros: np.ndarray
    plant_zeros: np.ndarray
    removed_modes: np.ndarray
    uncertainty: str
    weights: dict = field(default_factory=dict)
    W_I_mag: np.ndarray | None = None
    W_P_mag: np.ndarray | None = None

    @property
    def nominal_performance(self) -> bool:
        return bool(self.nominal_stable and self.np_peak < 1.0)

    @property
    def robust_stability(self) -> bool:
        return bool(self.nominal_stable and self.rs_peak < 1.0)

    @property
    def robust_stability_mu(self) -> bool:
        return bool(self.nominal_stable and self.mu_rs_peak < 1.0)

    @property
    def robust_performance(self) -> bool:
        return bool(self.nominal_stable and self.rp_peak < 1.0)

    def to_dict(self, curves: bool = True) -> dict:
        """JSON-ready summary (non-finite numbers become None).

        Parameters
        ----------
        curves : bool
            Include the frequency grid and the sigma / mu curves (``sigma_*`` give the largest
            singular value only).
        """
        d = {
            "nominal_stable": self.nominal_stable,
            "nominal_performance": self.nominal_performance,
            "robust_stability": self.robust_stability,
            "robust_stability_mu": self.robust_stability_mu,
            "robust_performance": self.robust_performance,
            "np_peak": self.np_peak, "np_peak_freq": self.np_peak_freq,
            "rs_peak": self.rs_peak, "rs_peak_freq": self.rs_peak_freq,
            "mu_rs_peak": self.mu_rs_peak, "mu_rs_peak_freq": self.mu_rs_peak_freq,
            "rp_peak": self.rp_peak, "rp_peak_freq": self.rp_peak_freq,
            "mu_peak": self.rp_peak,
            "S_peak": self.S_peak, "T_peak": self.T_peak, "TI_peak": self.TI_peak,
            "max_pole_real": (float(np.max(self.closed_loop_poles.real))
                              if self.closed_loop_poles.size else None),
            "closed_loop_poles": _cplx_list(self.closed_loop_poles),
            "transmission_zeros": _cplx_list(self.transmission_zeros),
            "plant_zeros": _cplx_list(self.plant_zeros),
            "removed_modes": _cplx_list(self.removed_modes),
            "uncertainty": self.uncertainty,
            "weights": self.weights,
        }
        if curves:
            d.update({
                "omega": self.omega,
                "sigma_max": {"S": self.sigma_S[:, 0], "T": self.sigma_T[:, 0],
                              "T_I": self.sigma_TI[:, 0], "W_P S": self.sigma_WPS[:, 0],
                              "W_I T_I": self.sigma_WITI[:, 0]},
                "mu_RS": self.mu_RS, "mu_RP": self.mu_RP,
            })
        return _clean(d)


def _refine_peak(f, omega, values):
    """Maximise f(w) between the grid neighbours of the largest grid value (log-w golden search)."""
    from scipy.optimize import minimize_scalar

    k = int(np.argmax(values))
    best_w, best = float(omega[k]), float(values[k])
    lo = np.log(omega[max(k - 1, 0)])
    hi = np.log(omega[min(k + 1, len(omega) - 1)])
    if hi > lo:
        res = minimize_scalar(lambda lw: -f(math.exp(lw)), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-4})
        if -res.fun > best:
            best_w, best = math.exp(float(res.x)), float(-res.fun)
    return best, best_w


def robust_analysis(G, K_lti, W_I=None, W_P=None, omega=None, *, uncertainty: str = "complex",
                    minimal: bool = True) -> RobustAnalysis:
    """NS / NP / RS / RP of the MPC loop under multiplicative input uncertainty (S&P ch. 8).

    The loop is ``u = -K y`` with ``K = feedback_part(K_lti)``; the set-point path of the
    two-degree-of-freedom MPC does not enter these tests (it is outside the loop).  With
    ``S = (I + G K)^-1``, ``T = I - S``, ``T_I = K G (I + K G)^-1``:

    * NS: the closed-loop poles (`rovlab.control.mpc.lti_form.mpc_closed_loop`) in the open LHP;
    * NP: ``||W_P S||_inf < 1`` (S&P sec 2.8, 8.10);
    * RS: ``||W_I T_I||_inf < 1`` (S&P sec 8.5, small gain for ``G (I + W_I Delta_I)``), and the
      structured ``mu_{Delta_I}(W_I T_I) < 1`` for diagonal Delta_I (S&P sec 8.8-8.10);
    * RP: ``mu_Delta(N(jw)) < 1`` with ``N = [[-W_I T_I, -W_I K S], [W_P S G, W_P S]]`` and
      ``Delta = diag(delta_1 .. delta_n, Delta_P)``, Delta_P a full complex n x n block
      (S&P sec 8.10-8.11), AB13MD upper bound per frequency.

    H-infinity norms are AB13DD's (`rovlab.linear.lti.hinf_norm`), exact to its tolerance;
    the mu curves are on ``omega``, with the peak refined between the grid points around it.

    Parameters
    ----------
    G : control.StateSpace
        Square continuous plant, the MPC's measured outputs (for the ROV: thrust -> u, v, w, r,
        `rovlab.control.vehicle_channels.thrust_velocity_plant`).
    K_lti : control.StateSpace
        The ``[y; r] -> u`` controller (`rovlab.control.mpc.lti_form.decentralized_mpc_lti`).
    W_I, W_P : None or control.StateSpace
        n x n stable weights; None means `input_uncertainty_weight` and `performance_weight` with
        their defaults.
    omega : None or array_like
        Frequency grid (rad/s, > 0); default `DEFAULT_OMEGA` (1e-3 .. 1e3, 300 points).
    uncertainty : "complex" | "real"
        Type of the Delta_I scalars: complex (dynamic uncertainty, S&P's default) or real
        (parametric gain errors).  Real mu is discontinuous in the matrix (a real delta cannot
        cancel a complex loop gain), so its curve need not approach its value at w = 0; S&P
        (sec 8.9) advise a little complex uncertainty alongside it.
    minimal : bool
        Remove G's uncontrollable and unobservable modes first (SLICOT TB01PD).  The ROV's velocity
        plant carries the positions, integrators the velocities never see; kept, they are poles at
        s = 0 of the loop and NS fails.  The removed poles are reported in ``removed_modes``.

    Returns
    -------
    RobustAnalysis

    Raises
    ------
    InputError
        Bad plant, controller, weights, grid or uncertainty type.
    """
    own = "robust_analysis"
    _check_controller(G, K_lti, own)
    if uncertainty not in ("complex", "real"):
        raise InputError(f"{own}: uncertainty = {uncertainty!r}; choose 'complex' or 'real'")
    n = G.ninputs
    W_I = input_uncertainty_weight(n=n) if W_I is None else _check_weight(W_I, n, "W_I", own)
    W_P = performance_weight(n=n) if W_P is None else _check_weight(W_P, n, "W_P", own)
    w = DEFAULT_OMEGA if omega is None else np.asarray(omega, float).reshape(-1)
    if w.size < 2 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InputError(f"{own}: omega needs at least two finite frequencies > 0")
    w = np.sort(w)
    Gm = minimal_realization(G) if minimal else G
    removed = _removed_modes(np.asarray(G.A), np.asarray(Gm.A)) if minimal else np.zeros(0, complex)
    K = feedback_part(K_lti)

    # ---- NS: internal stability of the interconnection (S&P sec 4.7)
    cl = mpc_closed_loop(Gm, K_lti)
    poles = np.linalg.eigvals(cl.A)
    ns = bool(poles.size == 0 or np.max(poles.real) < 0)

    # ---- frequency curves
    Gj, Kj = _freq(Gm, w), _freq(K, w)
    WIj, WPj = _freq(W_I, w), _freq(W_P, w)
    resp = _loop_responses(Gj, Kj)
    WITI = WIj @ resp["TI"]
    WPS = WPj @ resp["S"]
    itype_I = 2 if uncertainty == "complex" else 1
    nb_rs, it_rs = [1] * n, [itype_I] * n
    nb_rp, it_rp = [1] * n + [n], [itype_I] * n + [2]
    mu_rs = mu_upper_bound(-WITI, nb_rs, it_rs)
    mu_rp = mu_upper_bound(_N(resp, WIj, WPj), nb_rp, it_rp)

    # ---- peaks
    inf = math.inf
    np_pk = np_f = rs_pk = rs_f = s_pk = t_pk = ti_pk = inf
    mu_rs_pk = mu_rs_f = rp_pk = rp_f = inf
    if ns:
        S_ss, TI_ss = _ss_loop(Gm, K)
        np_pk, np_f = hinf_norm(control.series(S_ss, W_P))
        rs_pk, rs_f = hinf_norm(control.series(TI_ss, W_I))
        s_pk = hinf_norm(S_ss)[0]
        t_pk = hinf_norm(control.feedback(control.series(K, Gm),
                                          control.ss([], [], [], np.eye(G.noutputs))))[0]
        ti_pk = hinf_norm(TI_ss)[0]

        def at(x, which):
            r = _loop_responses(_freq(Gm, [x]), _freq(K, [x]))
            wi, wp = _freq(W_I, [x]), _freq(W_P, [x])
            if which == "rs":
                return mu_upper_bound(-(wi @ r["TI"])[0], nb_rs, it_rs)
            return mu_upper_bound(_N(r, wi, wp)[0], nb_rp, it_rp)

        mu_rs_pk, mu_rs_f = _refine_peak(lambda x: at(x, "rs"), w, mu_rs)
        rp_pk, rp_f = _refine_peak(lambda x: at(x, "rp"), w, mu_rp)

    # ---- zeros for the pole-zero map (paper 000 Fig. 13)
    q = G.noutputs
    T_ry = control.ss(cl.A, np.asarray(cl.B)[:, :q], np.asarray(cl.C)[:q], np.asarray(cl.D)[:q, :q])
    tz = _zeros(minimal_realization(T_ry))
    pz = _zeros(Gm)

    return RobustAnalysis(
        omega=w, sigma_S=_svd(resp["S"]), sigma_T=_svd(resp["T"]), sigma_TI=_svd(resp["TI"]),
        sigma_WPS=_svd(WPS), sigma_WITI=_svd(WITI), mu_RS=mu_rs, mu_RP=mu_rp,
        nominal_stable=ns, np_peak=float(np_pk), np_peak_freq=float(np_f), rs_peak=float(rs_pk),
        rs_peak_freq=float(rs_f), mu_rs_peak=float(mu_rs_pk), mu_rs_peak_freq=float(mu_rs_f),
        rp_peak=float(rp_pk), rp_peak_freq=float(rp_f), S_peak=float(s_pk), T_peak=float(t_pk),
        TI_peak=float(ti_pk), closed_loop_poles=poles, transmission_zeros=tz, plant_zeros=pz,
        removed_modes=removed, uncertainty=uncertainty,
        weights={"W_I": _weight_summary(W_I), "W_P": _weight_summary(W_P)},
        W_I_mag=np.abs(np.diagonal(WIj, axis1=1, axis2=2)),
        W_P_mag=np.abs(np.diagonal(WPj, axis1=1, axis2=2)))


def _zeros(sys) -> np.ndarray:
    """Invariant zeros (SLICOT AB08ND through python-control); finite ones only."""
    if sys.nstates == 0:
        return np.zeros(0, complex)
    try:
        z = np.asarray(sys.zeros(), complex)
    except Exception as exc:  # pragma: no cover - slycot/scipy failure
        log.warning("robust_analysis: transmission zeros not computed (%s)", exc)
        return np.zeros(0, complex)
    return z[np.isfinite(z)]


# ---------------------------------------------------------------------------------------------
# current sweep (paper 000 Fig. 14)
# ---------------------------------------------------------------------------------------------

#: states the velocity loop does not see, truncated from the plant in a current
_OUTSIDE = ("x", "y", "z", "psi")


def current_plant(vehicle, speed: float, attack: float = math.radians(45.0),
                  sideslip: float = math.radians(45.0), *, input_map=None, input_labels=None) -> control.StateSpace:
    """The vehicle holding station in a current: plant inputs -> body velocities and roll, pitch.

    `rovlab.linear.linearize.linearize` at ``OperatingPoint.in_current(speed, attack, sideslip)``
    (thrust inputs, thruster states), outputs ``u v w p q r phi theta``, with the states x, y, z
    and psi truncated:

    * x, y, z never enter the dynamics (the current is uniform), so they are unobservable
      integrators of the velocities;
    * psi enters only by turning the NED current into the body frame.  Paper 000 gives its
      current relative to the body (attack and sideslip angles), so it has no such coupling; and
      with it, any heading offset is an equilibrium of a velocity loop with integral action, a
      closed-loop pole at exactly s = 0 that would make internal stability undefined at every
      speed > 0.  Truncating psi holds the current's direction fixed in the body, as paper 000
      does.  (phi and theta stay: their restoring moments are part of the velocity dynamics.)

    Parameters
    ----------
    vehicle : rovlab.model.vehicle.Vehicle
    speed : float
        Current speed (m/s), >= 0.
    attack, sideslip : float
        Current direction angles (rad), as `OperatingPoint.in_current`.
    input_map : None or (n_thrusters, m) array
        Thrust demands per plant input (`rovlab.linear.plants.Plant.allocation`: the identity
        for a thrust plant, the allocation's columns for a tau_c plant); default the thrusts.
    input_labels : names of the m inputs (default the thrust demands').

    Returns
    -------
    control.StateSpace
        Continuous, the plant's inputs, outputs u, v, w, p, q, r, phi, theta.
    """
    from rovlab.linear.linearize import OperatingPoint, linearize

    speed = _number("current_plant: speed", speed, allow_zero=True)
    for name, v in (("attack", attack), ("sideslip", sideslip)):
        try:
            if not math.isfinite(float(v)):
                raise ValueError
        except (TypeError, ValueError):
            raise InputError(f"current_plant: {name} = {v!r} must be a finite angle (rad)") from None
    lin = linearize(vehicle, OperatingPoint.in_current(speed, float(attack), float(sideslip)),
                    inputs="thrust", outputs="state", thruster_states=True).sys
    labels = list(lin.state_labels)
    keep = [i for i, s in enumerate(labels) if s not in _OUTSIDE]
    A = np.asarray(lin.A)[np.ix_(keep, keep)]
    B = np.asarray(lin.B)[keep]
    ins = list(lin.input_labels)
    if input_map is not None:
        M = np.asarray(input_map, float)
        if M.shape[0] != B.shape[1]:
            raise InputError(f"current_plant: input_map has {M.shape[0]} rows for {B.shape[1]} thrusters")
        B = B @ M
        ins = list(input_labels) if input_labels is not None else [f"u{i + 1}" for i in range(M.shape[1])]
    rows = list(range(6)) + [labels.index("phi"), labels.index("theta")]
    C = np.asarray(lin.C)[np.ix_(rows, keep)]
    return control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=ins,
                      outputs=["u", "v", "w", "p", "q", "r", "phi", "theta"],
                      states=[labels[i] for i in keep], name="current_plant")


def plant_rows(plant) -> tuple:
    """Rows of `current_plant`'s outputs that a vehicle plant measures (its channels' velocities,
    or roll / pitch angles for its directly regulated channels)."""
    direct = plant.direct if plant.direct is not None else np.zeros(plant.n, bool)
    return tuple(int(6 + (i - 3)) if d else int(i) for i, d in zip(plant.channels.index, direct))


def _rows(plant, rows):
    return control.ss(plant.A, plant.B, np.asarray(plant.C)[list(rows)],
                      np.asarray(plant.D)[list(rows)], inputs=list(plant.input_labels),
                      outputs=[plant.output_labels[i] for i in rows])


def _sweep_point(vehicle, K_lti, speed, attack, sideslip, W_I, rows, input_map=None):
    """One speed of the sweep: stability, per-output norms, RS margin."""
    P6 = current_plant(vehicle, speed, attack, sideslip, input_map=input_map)
    q = K_lti.ninputs // 2
    cl = mpc_closed_loop(P6, K_lti, measured=rows)
    poles = np.linalg.eigvals(cl.A)
    stable = bool(np.max(poles.real) < 0)
    norms, linf = {}, {}
    Bd = np.asarray(cl.B)[:, q:]          # input (thrust) disturbance columns
    Dd = np.asarray(cl.D)[:, q:]
    for k, name in enumerate(P6.output_labels[:6]):
        # AB13DD gives the L-infinity norm (peak gain over w) of any system without poles on the
        # imaginary axis; it is the H-infinity norm only for a stable loop
        try:
            linf[name] = hinf_norm(control.ss(cl.A, Bd, np.asarray(cl.C)[[k]], Dd[[k]]))[0]
        except Exception:  # slycot error: a pole on (or numerically at) the imaginary axis
            linf[name] = math.inf
        norms[name] = linf[name] if stable else math.inf
    G4 = _rows(P6, rows)
    if stable:
        _, TI = _ss_loop(G4, feedback_part(K_lti))
        rs = hinf_norm(control.series(TI, W_I))[0]
    else:
        rs = math.inf
    # diagnostics of the plant itself: a controller with integral action in every channel that
    # stabilises G cannot stabilise a G' (with as many unstable poles) whose det G'(0) has the
    # other sign -- a real transmission zero crossing s = 0 into the RHP (S&P sec 6.10)
    A = np.asarray(G4.A)
    try:
        G0 = np.asarray(G4.D) - np.asarray(G4.C) @ np.linalg.solve(A, np.asarray(G4.B))
        det0 = float(np.linalg.det(G0))
    except np.linalg.LinAlgError:
        det0 = math.nan
    z = _zeros(minimal_realization(G4))
    return {"speed": float(speed), "hinf_norm": norms, "linf_norm": linf, "stable": stable,
            "rs_margin": float(rs),
            "max_pole_real": float(np.max(poles.real)), "det_G0": det0,
            "rhp_zeros": _cplx_list(z[z.real > 0])}


@dataclass(frozen=True)
class CurrentSweep:
    """The MPC designed at hover, in currents of growing speed (paper 000 Fig. 14).

    Attributes
    ----------
    points : list of dict, one per speed: ``speed`` (m/s), ``hinf_norm`` {u, v, w, p, q, r}
        (H-infinity norm of the row of the closed loop from a thrust disturbance to that velocity,
        (m/s)/N or (rad/s)/N; inf when unstable), ``linf_norm`` (the same rows' peak gain over
        frequency, defined also for an unstable loop -- what a plot of "the norm" vs speed shows
        when stability is not checked), ``stable``, ``rs_margin``
        (``||W_I T_I||_inf``, inf when unstable), ``max_pole_real`` (largest real part of the
        closed-loop poles, 1/s), ``det_G0`` (det of the measured plant's steady-state gain,
        (m/s)^3 (rad/s) / N^4) and ``rhp_zeros`` (its right-half-plane transmission zeros).
    robust_limit_speed : float
        Largest speed up to which the loop is stable and ``rs_margin < 1``, located by bisection
        between the last good and the first bad grid point (to ``tol``); the largest grid speed
        when every point passes (``limit_reached`` False), 0 when hover already fails.
    limit_reached : bool
        A grid point failed.
    limit_cause : str
        "unstable", "robust stability" or "" (what failed first above the limit).
    explanation : str
        What the numbers at the limit show (e.g. a sign change of det G(0)).
    attack, sideslip : float (rad).
    """

    points: list
    robust_limit_speed: float
    limit_reached: bool
    limit_cause: str
    attack: float
    sideslip: float
    explanation: str = ""

    @property
    def speeds(self) -> np.ndarray:
        return np.array([p["speed"] for p in self.points])

    def norms(self, name: str) -> np.ndarray:
        """H-infinity norm of output ``name`` (u, v, w, p, q or r) at each speed (inf: unstable)."""
        if name not in _NU:
            raise InputError(f"CurrentSweep.norms: {name!r} is not one of {', '.join(_NU)}")
        return np.array([p["hinf_norm"][name] for p in self.points])

    def to_dict(self) -> dict:
        """JSON-ready (non-finite numbers become None)."""
        return _clean({"current_sweep": self.points, "robust_limit_speed": self.robust_limit_speed,
                       "limit_reached": self.limit_reached, "limit_cause": self.limit_cause,
                       "explanation": self.explanation,
                       "attack_deg": math.degrees(self.attack),
                       "sideslip_deg": math.degrees(self.sideslip)})


def current_sweep(vehicle, K_lti, speeds: Sequence[float] = tuple(range(11)),
                  attack: float = math.radians(45.0), sideslip: float = math.radians(45.0),
                  W_I=None, *, rows: Sequence[int] | None = None, tol: float = 1e-3,
                  input_map=None) -> CurrentSweep:
    """Robustness of the hover-designed MPC to a steady current (paper 000 Fig. 14).

    For each speed the vehicle is linearised holding station in the current (`current_plant`),
    the MPC designed at hover closes the loop on the measured velocities ``rows`` (u, v, w, r),
    and the H-infinity norm of each velocity's response to a thrust (input) disturbance is
    computed (AB13DD), with the RS margin ``||W_I T_I||_inf`` of S&P sec 8.5.  Paper 000 steps the
    speed by 1 m/s to 10 m/s with attack = sideslip = 45 deg and reports the loop robust up to
    about 3 m/s, the norms rising sharply beyond.

    The current changes the linear plant through the terms at the relative velocity
    ``nu_r = nu - R(Theta)^T v_c``: the Coriolis and added-mass (Munk) terms, ``2 D_q |nu_r|`` for
    quadratic damping, and -- the one that matters for the shipped RRC ROV II -- the attitude
    dependence of the body-frame current: the drag ``D R(Theta)^T v_c`` changes with roll and
    pitch, ``d/dTheta ~ D V_c``, against the hydrostatic restoring stiffness ``W BG``.  Measured on
    the shipped vehicle: the speed at which det G(0) changes sign is 0.353 m/s, unchanged with the
    added mass scaled by 1e-6 or 2, doubled with BG doubled (0.70 m/s) and halved with the
    damping doubled (0.17 m/s), i.e. proportional to ``W BG / D``.

    Parameters
    ----------
    vehicle : rovlab.model.vehicle.Vehicle
    K_lti : control.StateSpace
        ``[y; r] -> u`` controller on the thrust inputs (`decentralized_mpc_lti`).
    speeds : sequence of float
        Current speeds (m/s), >= 0; sorted before use.
    attack, sideslip : float
        Current direction (rad); default 45 deg each (paper 000).
    W_I : None or control.StateSpace
        Input-uncertainty weight; default `input_uncertainty_weight`.
    rows : sequence of int
        Rows of `current_plant`'s outputs (u v w p q r phi theta) the controller measures
        (default the velocities of the vehicle's controlled DOFs; `plant_rows` of a vehicle plant).
    input_map : None or (n_thrusters, m): the plant inputs' thrusts (`current_plant`).
    tol : float
        Bisection tolerance on the limit speed (m/s), > 0.

    Returns
    -------
    CurrentSweep

    Raises
    ------
    InputError
        Bad speeds, angles, controller or weight.
    """
    own = "current_sweep"
    sp = np.sort(np.asarray(speeds, float).reshape(-1))
    if sp.size == 0 or not np.all(np.isfinite(sp)) or np.any(sp < 0):
        raise InputError(f"{own}: speeds must be a non-empty sequence of finite speeds >= 0 (m/s)")
    tol = _number(f"{own}: tol", tol)
    rows = tuple(int(r) for r in (vehicle.channels.dofs if rows is None else rows))
    if not isinstance(K_lti, control.StateSpace) or K_lti.ninputs != 2 * len(rows):
        raise InputError(f"{own}: K_lti must be a [y; r] -> u StateSpace with {2 * len(rows)} "
                         f"inputs for the measured rows {rows}")
    m = vehicle.n_thrusters if input_map is None else np.asarray(input_map).shape[1]
    if K_lti.noutputs != m:
        raise InputError(f"{own}: K_lti has {K_lti.noutputs} outputs, the plant {m} inputs")
    W_I = (input_uncertainty_weight(n=m) if W_I is None else _check_weight(W_I, m, "W_I", own))

    def point(s):
        return _sweep_point(vehicle, K_lti, s, attack, sideslip, W_I, rows, input_map)

    def ok(p):
        return p["stable"] and p["rs_margin"] < 1.0

    points = [point(s) for s in sp]
    bad = [i for i, p in enumerate(points) if not ok(p)]
    p_lo = p_hi = None
    if not bad:
        limit, reached, cause = float(sp[-1]), False, ""
    elif bad[0] == 0:
        limit, reached, p_hi = 0.0, True, points[0]
    else:
        lo, hi = float(sp[bad[0] - 1]), float(sp[bad[0]])
        p_lo, p_hi = points[bad[0] - 1], points[bad[0]]
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            pm = point(mid)
            if ok(pm):
                lo, p_lo = mid, pm
            else:
                hi, p_hi = mid, pm
        limit, reached = lo, True
    if p_hi is not None:
        cause = "unstable" if not p_hi["stable"] else "robust stability"
    explanation = _explain(p_lo, p_hi, cause) if reached else (
        f"stable with ||W_I T_I||_inf < 1 at every speed up to {sp[-1]:g} m/s")
    return CurrentSweep(points=points, robust_limit_speed=float(limit), limit_reached=reached,
                        limit_cause=cause, attack=float(attack), sideslip=float(sideslip),
                        explanation=explanation)


def _explain(p_lo, p_hi, cause):
    """What the numbers at the limit say (built from them, not written in advance)."""
    txt = (f"at {p_hi['speed']:.4g} m/s the loop is "
           + ("unstable (largest closed-loop pole real part "
              f"{p_hi['max_pole_real']:.3g} 1/s)" if cause == "unstable" else
              f"stable but ||W_I T_I||_inf = {p_hi['rs_margin']:.3g} >= 1"))
    if p_lo is not None and np.isfinite(p_lo["det_G0"]) and np.isfinite(p_hi["det_G0"]) \
            and np.sign(p_lo["det_G0"]) != np.sign(p_hi["det_G0"]):
        txt += (f"; det G(0) of the measured plant changes sign between {p_lo['speed']:.4g} and "
                f"{p_hi['speed']:.4g} m/s (a real transmission zero crosses s = 0 into the right "
                "half-plane), so a controller with integral action in every channel that "
                "stabilises the plant below cannot stabilise it above (S&P sec 6.10)")
    elif p_hi.get("rhp_zeros"):
        txt += f"; the measured plant has right-half-plane zeros {p_hi['rhp_zeros']}"
    return txt


# ---------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RobustStudy:
    """Paper 000's robust analysis of the decentralized velocity MPC: hover and current sweep.

    Attributes
    ----------
    hover : RobustAnalysis
    sweep : CurrentSweep
    K_lti : control.StateSpace, the controller analysed.
    plant : control.StateSpace, the hover plant thrust -> u, v, w, r.
    W_I, W_P : the weights.
    """

    hover: RobustAnalysis
    sweep: CurrentSweep
    K_lti: control.StateSpace
    plant: control.StateSpace
    W_I: control.StateSpace
    W_P: control.StateSpace

    def to_dict(self, curves: bool = False) -> dict:
        """The results.json entries: ``current_sweep``, ``mu_peak`` (peak of the RP mu bound),
        ``robust_limit_speed``, ``nominal_stable``, ``np_peak``, ``rs_peak``, ``rp_peak``, and the
        hover analysis in ``hover`` (its curves with ``curves=True``)."""
        h = self.hover
        s = self.sweep.to_dict()
        return _clean({
            "current_sweep": s["current_sweep"],
            "mu_peak": h.rp_peak,
            "robust_limit_speed": self.sweep.robust_limit_speed,
            "robust_limit_reached": self.sweep.limit_reached,
            "robust_limit_cause": self.sweep.limit_cause,
            "robust_limit_explanation": self.sweep.explanation,
            "nominal_stable": h.nominal_stable,
            "np_peak": h.np_peak, "rs_peak": h.rs_peak, "rp_peak": h.rp_peak,
            "mu_rs_peak": h.mu_rs_peak,
            "current_attack_deg": s["attack_deg"], "current_sideslip_deg": s["sideslip_deg"],
            "hover": h.to_dict(curves=curves),
        })


def robust_study(vehicle=None, *, dt: float = 0.01, speeds: Sequence[float] = tuple(range(11)),
                 attack: float = math.radians(45.0), sideslip: float = math.radians(45.0),
                 W_I=None, W_P=None, omega=None, uncertainty: str = "complex",
                 params: dict | None = None) -> RobustStudy:
    """Paper 000's robust analysis end to end for a vehicle (default the shipped RRC ROV II).

    Designs paper 000's decentralized velocity MPC for the vehicle (`rovlab.presets`,
    ``"mpc-velocity"`` with ``params``: Edmunds scaling of the velocity plant, one Laguerre MPC per
    block), takes its unconstrained LTI form, runs `robust_analysis` at hover and
    `current_sweep` over ``speeds``.

    Parameters
    ----------
    vehicle : None or Vehicle
    dt : float
        MPC sample time (s); the LTI form does not depend on it except through the design.
    speeds, attack, sideslip : see `current_sweep`.
    W_I, W_P, omega, uncertainty : see `robust_analysis`.
    params : design parameters of ``mpc-velocity`` (`rovlab.presets.parameter_names`).

    Returns
    -------
    RobustStudy
    """
    from rovlab.model.vehicle import Vehicle

    v = Vehicle.from_file() if vehicle is None else vehicle
    hover, K_lti, plant, W_I, W_P = hover_robustness(v, dt=dt, W_I=W_I, W_P=W_P, omega=omega,
                                                     uncertainty=uncertainty, params=params)
    sweep = current_sweep(v, K_lti, speeds, attack, sideslip, W_I, rows=plant_rows(plant),
                          input_map=plant.allocation)
    return RobustStudy(hover=hover, sweep=sweep, K_lti=K_lti, plant=plant.sys, W_I=W_I, W_P=W_P)


def hover_robustness(vehicle, *, dt: float = 0.01, W_I=None, W_P=None, omega=None,
                     uncertainty: str = "complex", params: dict | None = None):
    """The hover half of `robust_study`: paper 000's velocity MPC designed for ``vehicle``
    (``"mpc-velocity"`` with ``params``), its unconstrained LTI form and `robust_analysis` at hover.

    Returns
    -------
    (RobustAnalysis, K_lti, physical Plant, W_I, W_P)
    """
    from rovlab.control.mpc.lti_form import decentralized_mpc_lti
    from rovlab.presets import design_controller

    vd = design_controller(vehicle, "mpc-velocity", params=params, dt=dt)
    plant = vd.plant.physical()
    G = plant.sys
    K_lti = decentralized_mpc_lti(vd.design.inner.controller_)
    n = G.ninputs
    W_I = input_uncertainty_weight(n=n) if W_I is None else W_I
    W_P = performance_weight(n=n) if W_P is None else W_P
    return robust_analysis(G, K_lti, W_I, W_P, omega, uncertainty=uncertainty), K_lti, plant, W_I, W_P


# ---------------------------------------------------------------------------------------------
# the two current limits
# ---------------------------------------------------------------------------------------------

def current_limits(vehicle, *, params: dict | None = None, quick: bool = False,
                   attack_deg: float = 45.0, sideslip_deg: float = 45.0, heading: float = 0.0,
                   dt: float = 0.01, W_I=None) -> dict:
    """The two current limits of a vehicle and its velocity MPC (paper 000 sec "Robust analysis
    on ROV subjected to underwater current", Fig. 14), each with its cause.

    - **stability**: the speed up to which the hover-designed MPC (`"mpc-velocity"` with
      ``params``, its unconstrained LTI form) stays stable with ``||W_I T_I||_inf < 1`` on the
      plant linearised in the current (`current_sweep`): a property of the loop.
    - **station keeping**: the speed above which the thrusters cannot supply the steady force
      that holds the vehicle still (`rovlab.sim.holding.station_keeping_limit`), at ``heading``
      and at the best of 72 headings: a property of the vehicle, binding whatever the controller.

    Parameters
    ----------
    vehicle : Vehicle
    params : design parameters of ``mpc-velocity``
    quick : coarser speed grid and heading scan
    attack_deg, sideslip_deg : the current's direction (paper 000: 45 deg each)
    heading : the vehicle's heading for the fixed-heading limit (rad)
    dt : MPC sample time (s)
    W_I : input-uncertainty weight of the stability limit's RS margin (default
        `input_uncertainty_weight`)

    Returns
    -------
    dict : ``stability`` {speed, cause, explanation}, ``station_keeping`` {speed, cause,
        heading_deg, best_heading_speed, best_heading_deg, best_heading_cause}, ``binding``
        (which of the two is lower)
    """
    from rovlab.control.mpc.lti_form import decentralized_mpc_lti
    from rovlab.presets import design_controller
    from rovlab.sim.holding import best_heading_limit, station_keeping_limit

    a, b = math.radians(attack_deg), math.radians(sideslip_deg)
    vd = design_controller(vehicle, "mpc-velocity", params=params, dt=dt)
    plant = vd.plant.physical()
    K_lti = decentralized_mpc_lti(vd.design.inner.controller_)
    speeds = (0.0, 0.5, 1.0, 3.0, 10.0) if quick else tuple(float(x) for x in range(11))
    sw = current_sweep(vehicle, K_lti, speeds, a, b, W_I, rows=plant_rows(plant), input_map=plant.allocation)
    sk = station_keeping_limit(vehicle, a, b, heading=heading)
    best = best_heading_limit(vehicle, a, b, n_headings=24 if quick else 72)
    stab = {"speed": sw.robust_limit_speed, "reached": sw.limit_reached, "cause": sw.limit_cause,
            "explanation": sw.explanation}
    keep = {**sk.to_dict(), "best_heading_speed": best.speed, "best_heading_deg": float(math.degrees(best.heading)),
            "best_heading_cause": best.cause}
    return {"stability": stab, "station_keeping": keep, "attack_deg": attack_deg, "sideslip_deg": sideslip_deg,
            "binding": "station keeping" if sk.speed < sw.robust_limit_speed else "stability"}


#: the reconstructed thruster heights whose effect on the current limits the robust stage reports
#: (paper 001 eq 8 lost its lever-arm symbols; rrc_rov2.toml [provenance] "thrusters"): the
#: inclined pair's and the horizontal pair's z, moved by this much (m) either way
GEOMETRY_STEP = 0.1


def geometry_sensitivity(vehicle, *, params: dict | None = None, quick: bool = False,
                         step: float = GEOMETRY_STEP) -> list:
    """Both current limits (`current_limits`) with each thruster group's height moved by
    ``step`` either way: the groups of thrusters with parallel directions (the RRC ROV II: the
    horizontal pair T1, T2 and the inclined V pair T3, T4, taken together as they share the
    reconstructed height).

    Returns
    -------
    list of dict : group, thrusters, dz, z, stability, station_keeping, best_heading
    """
    groups: dict = {}
    for t in vehicle.spec.thrusters:
        d = np.asarray(t.direction, float)
        key = "horizontal" if abs(d[2]) < 1e-9 else ("vertical" if abs(d[0]) + abs(d[1]) < 1e-9 else "inclined")
        groups.setdefault(key, []).append(t)
    rows = []
    for key, ts in groups.items():
        for dz in (-step, step):
            changes = {f"thrusters.{t.name}.position.2": float(t.position[2]) + dz for t in ts}
            lim = current_limits(vehicle.with_fields(changes), params=params, quick=quick)
            rows.append({"group": key, "thrusters": [t.name for t in ts], "dz": dz,
                         "z": [float(t.position[2]) + dz for t in ts],
                         "stability": lim["stability"]["speed"], "station_keeping": lim["station_keeping"]["speed"],
                         "best_heading": lim["station_keeping"]["best_heading_speed"]})
    return rows
