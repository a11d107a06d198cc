"""Static 3-D elastic-catenary tether and the force it puts on the ROV ([001] sec 3.4, eq 40-42).

The tether of [001] is modelled with Sagatun's static method: the cable is in equilibrium under
its own submerged weight and the two end forces, so the tension vector varies linearly along the
unstretched arclength and the shape follows from integrating the tangent.  The unknown is the
end force; it is found by Newton's method so that the integrated cable reaches from the ROV to
the boat.  [001] then samples the ROV-end force while the boat drifts 0..20 m in x and in y and
fits a cubic polynomial in the drift (eq 41-42); :func:`fit_tether_cubic` regenerates that fit.

Conventions (all of this module)
--------------------------------
* NED world frame: x north, y east, **z down**; SI units (m, N, N/m).
* The unstretched arclength ``s`` runs from the **ROV end (s = 0)** to the **boat end
  (s = L)**.  With several elements, element 0 touches the ROV.
* ``T(s)`` is the tension *force vector* carried across the cross-section at ``s``: the force
  that the part of the cable beyond ``s`` (towards the boat) exerts on the part before it
  (towards the ROV).  It points along the tangent ``dr/ds`` (a cable only pulls).
* ``f = T(0)`` is then exactly the force the tether exerts on the ROV (``force_on_rov``): it
  points from the ROV into the cable.  Equilibrium of the cable piece [0, s], which carries its
  weight ``W_c s`` along +z, gives eq 40 of [001] in this convention::

      T(s) = f - W_c s e_z          (e_z = [0, 0, 1], down)

* The force on the boat is ``-T(L) = W_c L e_z - f``; hence the exact balance
  ``force_on_rov + force_on_boat = W_c L e_z`` (the two ends carry the whole cable weight, both
  z components adding up to +W_c L, i.e. the cable pulls its ends down by its weight in total).
* Elastic catenary geometry (Hooke's law on the tension magnitude, EA the axial stiffness)::

      dr/ds = T/|T| + T/EA
      r_boat - r_rov = ∫_0^L (T/|T| + T/EA) ds                      (*)

  The integral (*) has a closed form (planar catenary: asinh and sqrt of the tension ratios)
  which is used for the residual ``R(f) = ∫(...) - (r_boat - r_rov)`` and its analytic Jacobian.

Why the solver is robust
------------------------
The right-hand side of (*) is the gradient of the convex "complementary energy"
``Phi(f) = ∫_0^L (|T| + |T|^2 / (2 EA)) ds``.  The end force is therefore the unique minimiser
of the strictly convex function ``Psi(f) = Phi(f) - f . (r_boat - r_rov)``, and the residual's
Jacobian is that function's Hessian (symmetric positive definite).  Newton's method with a
backtracking line search on ``Psi`` converges from any initial guess, which is the behaviour
[001] reports for its Newton iteration from ``f0 = [4, 5, 180] N``.

Modelling limits
----------------
* No seabed or free-surface contact: the catenary may hang below any seabed and (in principle)
  rise above z = 0.  No current drag on the cable (it is a *static* model, as in [001]).
* Linear elasticity with no strength limit; ``max_strain`` in :func:`solve_tether` is the
  guard that decides when the ends are "farther apart than the stretched cable can reach".
* The paper's density 662.2 kg/m^3 is lighter than sea water (the cable would float), yet
  [001] uses a sinking submerged weight W_c = 1 N/m; the weight is taken as given and the
  density is stored for reference only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize

from rovlab.errors import RovlabError

__all__ = [
    "TetherError",
    "Cable",
    "TetherSolution",
    "TetherFit",
    "tether_span",
    "solve_tether",
    "planar_catenary",
    "fit_tether_cubic",
    "tether_wrench_body",
]

#: Initial guess of the end force printed in [001] sec 3.4 (N).
PAPER_F0 = (4.0, 5.0, 180.0)


class TetherError(RovlabError):
    """The tether model cannot be built or solved.

    Raised for bad cable data, unreachable ends and Newton failures; the message names the
    failing field or condition and what to try.
    """


# --------------------------------------------------------------------------------------------
# Cable description
# --------------------------------------------------------------------------------------------


def _positive(name: str, value, unit: str, allow_inf: bool = False) -> float:
    """Return ``value`` as float or raise TetherError naming the field and the unit expected."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TetherError(f"Cable.{name} must be a number in {unit} (got {value!r})")
    v = float(value)
    if math.isnan(v) or v <= 0.0 or (math.isinf(v) and not allow_inf):
        what = "a positive number" if allow_inf else "a positive finite number"
        raise TetherError(f"Cable.{name} must be {what} in {unit} (got {value!r}); give SI units")
    return v


def _per_element(name: str, value, unit: str, allow_inf: bool = False):
    """A scalar (float) or a per-element sequence (tuple of float) of positive values."""
    if isinstance(value, (str, bytes)):
        raise TetherError(f"Cable.{name} must be a number or a sequence of numbers (got {value!r})")
    if np.ndim(value) == 0:
        return _positive(name, value.item() if isinstance(value, np.ndarray) else value, unit,
                         allow_inf)
    seq = list(np.asarray(value, dtype=object).ravel()) if np.ndim(value) == 1 else None
    if seq is None or len(seq) == 0:
        raise TetherError(f"Cable.{name} must be a number or a 1-D sequence, one per element "
                          f"(got shape {np.shape(value)})")
    return tuple(_positive(f"{name}[{i}]", v, unit, allow_inf) for i, v in enumerate(seq))


@dataclass(frozen=True)
class Cable:
    """Tether properties; defaults are the RRC ROV tether of [001] sec 3.4.

    Parameters
    ----------
    length : float
        Unstretched length L (m).  [001]: 300 m.
    weight_per_length : float or sequence of float
        Submerged weight per unit unstretched length W_c (N/m), acting along +z (down).  A
        sequence gives one value per element (element 0 at the ROV).  [001]: 1 N/m.
    diameter : float
        Cable diameter d (m), used for the default EA.  [001]: 0.014 m.
    youngs_modulus : float
        Young's modulus E (Pa), used for the default EA.  [001]: 200 GPa.
    density : float
        Material density (kg/m^3).  [001]: 662.2.  Stored for reference only: the weight is
        ``weight_per_length`` as printed (662.2 kg/m^3 would actually float in sea water).
    EA : float, sequence of float or None
        Axial stiffness (N); ``math.inf`` gives an inextensible cable.  ``None`` (default)
        computes ``E pi d^2 / 4`` = 3.08e7 N.  [001] prints "EA = 3 x 10^4 N", which
        contradicts its own E and d by a factor of ~1000 (an exponent was most likely lost in
        typesetting), so the value consistent with E and d is the default; pass ``EA=3e4`` to
        reproduce the printed number.  A sequence gives one value per element.  After
        construction ``EA`` holds the resolved value, so ``dataclasses.replace`` with a new
        diameter keeps the old EA unless ``EA=None`` is passed too.
    n_elements : int
        Number of equal-length elements the cable is divided into ([001] propagates the
        tension element to element).  With uniform properties the result equals the
        one-element closed form; per-element ``weight_per_length``/``EA`` need several
        elements.  If left at 1 while a sequence is given, it is set to the sequence length.

    Raises
    ------
    TetherError
        A value is not positive (and finite, except EA), or the per-element lengths disagree.
    """

    length: float = 300.0
    weight_per_length: float | tuple[float, ...] = 1.0
    diameter: float = 0.014
    youngs_modulus: float = 200e9
    density: float = 662.2
    EA: float | tuple[float, ...] | None = None
    n_elements: int = 1

    def __post_init__(self):
        # frozen dataclass: normalised values are written with object.__setattr__
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        put("length", _positive("length", self.length, "m"))
        put("diameter", _positive("diameter", self.diameter, "m"))
        put("youngs_modulus", _positive("youngs_modulus", self.youngs_modulus, "Pa"))
        put("density", _positive("density", self.density, "kg/m^3"))
        n = self.n_elements
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise TetherError(f"Cable.n_elements must be a positive integer (got {n!r})")
        n = int(n)
        w = _per_element("weight_per_length", self.weight_per_length, "N/m")
        ea = self.EA
        if ea is None:
            ea = self.youngs_modulus * math.pi * self.diameter**2 / 4.0
        ea = _per_element("EA", ea, "N", allow_inf=True)
        lengths = {len(v) for v in (w, ea) if isinstance(v, tuple)}
        if len(lengths) > 1:
            raise TetherError(
                f"Cable.weight_per_length and Cable.EA give different element counts "
                f"{sorted(lengths)}; give both per element with the same length, or one as a scalar"
            )
        if lengths:
            m = lengths.pop()
            if n not in (1, m):
                raise TetherError(
                    f"Cable.n_elements = {n} but per-element properties have {m} entries; "
                    f"make them agree (or leave n_elements at its default)"
                )
            n = m
        put("n_elements", n)
        put("weight_per_length", w)
        put("EA", ea)

    @property
    def element_length(self) -> float:
        """Unstretched length of one element (m)."""
        return self.length / self.n_elements

    @property
    def element_weights(self) -> np.ndarray:
        """Weight per length of each element (N/m), element 0 at the ROV."""
        return np.broadcast_to(np.asarray(self.weight_per_length, float), (self.n_elements,)).copy()

    @property
    def element_EA(self) -> np.ndarray:
        """Axial stiffness of each element (N), element 0 at the ROV."""
        return np.broadcast_to(np.asarray(self.EA, float), (self.n_elements,)).copy()

    @property
    def total_weight(self) -> float:
        """Submerged weight of the whole cable (N)."""
        return float(np.sum(self.element_weights) * self.element_length)


# --------------------------------------------------------------------------------------------
# Closed-form element integrals
# --------------------------------------------------------------------------------------------


def _asinh_diff(a: float, b: float, H: float, ra: float, rb: float, d: float) -> float:
    """asinh(a/H) - asinh(b/H) for a - b = d > 0, H > 0, without cancellation.

    The plain difference loses digits when both ratios are large and of the same sign (a taut
    cable); there the log-ratio form is used.  ``ra = hypot(H, a)``, ``rb = hypot(H, b)``.
    """
    s = ra + rb
    if b >= 0.0:
        return math.log1p(d * (s + a + b) / (s * (b + rb)))
    if a <= 0.0:  # asinh is odd: mirror to the case above
        return math.log1p(d * (s - a - b) / (s * (ra - a)))
    # opposite signs: both logs are positive, no cancellation; logs avoid overflow of a/H
    return math.log(a + ra) + math.log(rb - b) - 2.0 * math.log(H)


def _element(t0, w: float, l: float, inv_ea: float, jac: bool = False):
    """Span, Jacobian and complementary energy of one uniform element.

    ``t0`` is the tension vector at the element's ROV-side end; along the element
    ``T(h) = t0 - w h e_z`` for h in [0, l].  Returns ``(span, J, energy)`` where
    ``span = ∫ T/|T| + T/EA dh``, ``J = d span / d t0`` (None unless ``jac``) and
    ``energy = ∫ |T| + |T|^2/(2EA) dh`` (whose gradient is ``span``).
    """
    fx, fy, a = float(t0[0]), float(t0[1]), float(t0[2])
    d = w * l
    b = a - d  # vertical tension at the far end of the element
    H = math.hypot(fx, fy)
    ra, rb = math.hypot(H, a), math.hypot(H, b)
    s = ra + rb  # > 0 always, because a - b = d > 0
    # ∫ u/|T| dh = (ra - rb)/w = l (a + b)/(ra + rb): the quotient form has no cancellation
    dz = l * (a + b) / s + 0.5 * l * (a + b) * inv_ea
    if H > 0.0:
        G = _asinh_diff(a, b, H, ra, rb, d) / w  # = ∫ dh/|T|
        gh = G + l * inv_ea
        span = np.array([fx * gh, fy * gh, dz])
        e_geo = (a * ra - b * rb) / (2.0 * w) + 0.5 * H * H * G
    else:
        # vertical line: no horizontal span; ∫ dh/|T| is finite only if T does not vanish
        G = math.log(max(abs(a), abs(b)) / min(abs(a), abs(b))) / w if a * b > 0.0 else math.inf
        gh = G + l * inv_ea
        span = np.array([0.0, 0.0, dz])
        e_geo = (a * ra - b * rb) / (2.0 * w)
    energy = e_geo + 0.5 * l * (H * H + (a * a + a * b + b * b) / 3.0) * inv_ea
    if not jac:
        return span, None, energy
    # Derivatives of the closed form: with P = a/ra - b/rb (= w ∫ H^2/|T|^3 dh) and K = P/H^2,
    # dG/dH = -P/(w H) and dG/da = (1/ra - 1/rb)/w, which gives the blocks below.  For a, b of
    # the same sign P is rewritten as H^2 (a^2 - b^2)/((a rb + b ra) ra rb): no cancellation
    # for a taut cable and K stays finite as H -> 0.
    if a * b > 0.0:
        K = d * (a + b) / ((a * rb + b * ra) * ra * rb)
        P = H * H * K
    else:
        P = (a / ra if ra > 0 else 0.0) - (b / rb if rb > 0 else 0.0)
        K = P / (H * H) if H > 0.0 else math.inf
    c = -l * (a + b) / (s * ra * rb) if ra * rb > 0 else 0.0  # = (1/ra - 1/rb)/w
    kw = K / w if H > 0.0 else 0.0
    J = np.array(
        [
            [gh - kw * fx * fx, -kw * fx * fy, c * fx],
            [-kw * fx * fy, gh - kw * fy * fy, c * fy],
            [c * fx, c * fy, P / w + l * inv_ea],
        ]
    )
    return span, J, energy


class _Props:
    """Per-element arrays of a Cable, cached for the solver loop."""

    __slots__ = ("w", "inv_ea", "l", "n", "L", "W", "inextensible")

    def __init__(self, cable: Cable):
        self.w = [float(v) for v in cable.element_weights]
        self.inv_ea = [0.0 if math.isinf(v) else 1.0 / float(v) for v in cable.element_EA]
        self.n = cable.n_elements
        self.l = cable.element_length
        self.L = cable.length
        self.W = cable.total_weight
        self.inextensible = all(v == 0.0 for v in self.inv_ea)


def _chain(f, p: _Props, jac: bool = False):
    """Propagate the tension element to element ([001]): total span, Jacobian and energy.

    Element k starts with ``T_k = f - sum_{j<k} w_j l e_z``; since ``dT_k/df = I`` the total
    Jacobian is the sum of the element Jacobians.
    """
    t = np.array(f, dtype=float)
    span = np.zeros(3)
    J = np.zeros((3, 3)) if jac else None
    energy = 0.0
    for k in range(p.n):
        sp, Jk, ek = _element(t, p.w[k], p.l, p.inv_ea[k], jac)
        span += sp
        energy += ek
        if jac:
            J += Jk
        t[2] -= p.w[k] * p.l
    return span, J, energy


def tether_span(force_on_rov: ArrayLike, cable: Cable) -> tuple[np.ndarray, np.ndarray]:
    """End-to-end vector ``r_boat - r_rov`` of a cable loaded by ``force_on_rov``, and its Jacobian.

    This is the integral (*) of the module docs ([001] eq 40 integrated over the cable in closed
    form, element by element); the solver's residual is ``span - (r_boat - r_rov)``.

    Parameters
    ----------
    force_on_rov : array_like, shape (3,)
        Force the tether exerts on the ROV, NED (N).
    cable : Cable

    Returns
    -------
    span : ndarray, shape (3,)
        ``r_boat - r_rov`` (m, NED).
    jacobian : ndarray, shape (3, 3)
        ``d span / d force_on_rov`` (m/N), symmetric positive (semi-)definite.  Entries are
        infinite for a purely vertical force whose tension vanishes inside the cable.
    """
    f = _vec3("force_on_rov", force_on_rov)
    span, J, _ = _chain(f, _Props(cable), jac=True)
    return span, J


# --------------------------------------------------------------------------------------------
# Solver
# --------------------------------------------------------------------------------------------


def _vec3(name: str, v) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise TetherError(f"{name} must be 3 numbers (got {v!r})") from exc
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise TetherError(f"{name} must be 3 finite numbers, NED (got {v!r})")
    return a


@dataclass(frozen=True, eq=False)
class TetherSolution:
    """Static tether solution returned by :func:`solve_tether`.

    Attributes
    ----------
    force_on_rov : ndarray, shape (3,)
        Force the tether exerts on the ROV, NED (N).  Equals the tension vector T(0).
    force_on_boat : ndarray, shape (3,)
        Force the tether exerts on the boat, NED (N); ``force_on_rov + force_on_boat`` is
        ``[0, 0, W_c L]``.
    iterations : int
        Newton iterations used (bracketing iterations in the vertical special case).
    residual_norm : float
        ``|∫(T/|T| + T/EA) ds - (r_boat - r_rov)|`` at the solution (m).
    boat_ned, rov_ned : ndarray, shape (3,)
        The end positions solved for (m).
    cable : Cable
    max_strain : float
        Largest axial strain |T|/EA along the cable.
    """

    force_on_rov: np.ndarray
    force_on_boat: np.ndarray
    iterations: int
    residual_norm: float
    boat_ned: np.ndarray
    rov_ned: np.ndarray
    cable: Cable
    max_strain: float

    def profile(self, n: int = 100) -> np.ndarray:
        """Cable shape as ``n`` points equally spaced in unstretched arclength, boat to ROV.

        Returns
        -------
        ndarray, shape (n, 3)
            NED positions (m); row 0 is at the boat, row n-1 at the ROV (exact), and row 0
            matches ``boat_ned`` to within ``residual_norm``.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise TetherError(f"profile needs an integer n >= 2 points (got {n!r})")
        p = _Props(self.cable)
        # cumulative span and starting tension of each element, then one partial element per
        # sample: O(n + n_elements) closed-form evaluations
        starts = np.zeros((p.n + 1, 3))
        tens = np.zeros((p.n, 3))
        t = self.force_on_rov.astype(float).copy()
        for k in range(p.n):
            tens[k] = t
            starts[k + 1] = starts[k] + _element(t, p.w[k], p.l, p.inv_ea[k])[0]
            t[2] -= p.w[k] * p.l
        out = np.empty((int(n), 3))
        for j, s in enumerate(np.linspace(p.L, 0.0, int(n))):  # boat (s = L) first
            k = min(int(s / p.l), p.n - 1)
            h = s - k * p.l
            r = starts[k].copy()
            if h > 0.0:
                r += _element(tens[k], p.w[k], h, p.inv_ea[k])[0]
            out[j] = self.rov_ned + r
        return out


def _strain(f, p: _Props) -> tuple[float, float]:
    """Largest strain |T|/EA and the tension there.

    |T| is convex along each element, so the maximum sits at an element end.
    """
    t = np.array(f, float)
    best = (0.0, 0.0)
    for k in range(p.n):
        t1 = t - np.array([0.0, 0.0, p.w[k] * p.l])
        for tt in (t, t1):
            mag = float(np.linalg.norm(tt))
            best = max(best, (mag * p.inv_ea[k], mag))
        t = t1
    return best


def _solve_vertical(dz: float, p: _Props, tol_abs: float):
    """Zero horizontal span: by symmetry f is vertical and the span is monotone in f_z.

    The general closed form has a 0 * log(0) limit here (H -> 0), so the 1-D problem is solved
    by bracketing instead of the 3-D Newton iteration.
    """

    def g(fz):
        return _chain((0.0, 0.0, fz), p)[0][2] - dz

    lo, hi = -1.0 - p.W, 1.0 + 2.0 * p.W
    for _ in range(200):  # the span is at least linear in f_z far out (elastic), so this ends
        if g(lo) <= 0.0:
            break
        lo = 2.0 * lo - p.W
    for _ in range(200):
        if g(hi) >= 0.0:
            break
        hi = 2.0 * hi + p.W
    glo, ghi = g(lo), g(hi)
    if not (glo <= 0.0 <= ghi):
        raise TetherError(
            f"vertical tether: cannot bracket the end force (span error {glo:.3g}..{ghi:.3g} m); "
            "check that the cable is long enough and EA is finite and positive"
        )
    fz, info = optimize.brentq(g, lo, hi, xtol=1e-14 * max(1.0, p.W), rtol=4 * np.finfo(float).eps,
                               maxiter=500, full_output=True)
    return np.array([0.0, 0.0, fz]), int(info.iterations)


def _newton(f, delta, p: _Props, tol_abs: float, max_iter: int):
    """Damped Newton on the convex potential Psi(f) = Phi(f) - f . delta (module docs).

    Returns ``(f, iterations, residual_norm, status)`` with status ``"converged"``,
    ``"max_iter"`` or ``"stalled"`` (line search found no acceptable step).
    """
    dh = delta[:2]
    dh_norm = math.hypot(dh[0], dh[1])
    # Horizontal force parallel to the horizontal span; used to lift an iterate off H = 0, where
    # the Hessian has a log singularity and Newton would make no horizontal progress.
    h_lift = max(1e-12 * p.W, 0.5 * p.W * dh_norm / p.L)
    h_min = 1e-12 * max(p.W, 1.0)

    def lift(x):
        if math.hypot(x[0], x[1]) < h_min:
            x = x.copy()
            x[:2] = dh / dh_norm * h_lift
        return x

    def evaluate(x):
        span, J, e = _chain(x, p, jac=True)
        return span - delta, J, e - float(x @ delta)

    f = lift(np.asarray(f, float))
    R, J, psi = evaluate(f)
    rn = float(np.linalg.norm(R))
    for it in range(max_iter):
        if rn <= tol_abs:
            # one free polishing step: Newton is quadratic here, so this usually takes the
            # closure error from ~tol down to round-off (cleaner forces for the fits)
            try:
                fp = lift(f + np.linalg.solve(J, -R))
                rp = float(np.linalg.norm(evaluate(fp)[0]))
                if rp < rn:
                    f, rn = fp, rp
            except np.linalg.LinAlgError:
                pass
            return f, it, rn, "converged"
        try:
            step = np.linalg.solve(J, -R)
        except np.linalg.LinAlgError:
            step = None
        if step is None or not np.all(np.isfinite(step)) or float(R @ step) >= 0.0:
            # not a descent direction (numerically singular Hessian): steepest descent on Psi
            step = -R * (p.L / max(p.W, 1.0))
        slope = float(R @ step)  # directional derivative of Psi (its gradient is R)
        alpha, accepted = 1.0, False
        while alpha > 1e-14:
            fn = lift(f + alpha * step)
            Rn, Jn, psin = evaluate(fn)
            if np.all(np.isfinite(Rn)) and np.isfinite(psin):
                rnn = float(np.linalg.norm(Rn))
                armijo = psin <= psi + 1e-4 * alpha * slope
                # near the solution Psi changes below its round-off, so a step that lowers the
                # residual without raising Psi beyond round-off is accepted too
                noise = 1e-13 * (abs(psi) + abs(float(f @ delta)) + 1.0)
                if armijo or (rnn < rn and psin <= psi + noise):
                    accepted = True
                    break
            alpha *= 0.5
        if not accepted:
            return f, it + 1, rn, "stalled"
        f, R, J, psi, rn = fn, Rn, Jn, psin, rnn
    return f, max_iter, rn, "converged" if rn <= tol_abs else "max_iter"


def solve_tether(
    boat_ned: ArrayLike,
    rov_ned: ArrayLike,
    cable: Cable,
    f0: ArrayLike = PAPER_F0,
    tol: float = 1e-9,
    max_iter: int = 100,
    *,
    max_strain: float = 0.01,
) -> TetherSolution:
    """Static tether end forces by Sagatun's method ([001] sec 3.4, eq 40).

    Solves ``R(f) = ∫_0^L (T/|T| + T/EA) ds - (r_boat - r_rov) = 0`` for the end force
    ``f = force_on_rov`` with ``T(s) = f - W_c s e_z`` (module docs), using the closed-form
    integral, its analytic Jacobian and a damped Newton iteration that is globally convergent
    because ``R`` is the gradient of a strictly convex function.  Cables with several elements
    are integrated element to element as in [001].

    Parameters
    ----------
    boat_ned, rov_ned : array_like, shape (3,)
        End positions, NED (m).  Usually the boat is at z = 0 and the ROV at z > 0, but any
        positions work.
    cable : Cable
    f0 : array_like, shape (3,)
        Initial guess of ``force_on_rov`` (N); [001] uses [4, 5, 180].  Any finite guess
        converges; a nearby solution converges fastest.
    tol : float
        Convergence tolerance on the closure error relative to the cable length:
        ``|R| <= tol * max(L, 1 m)``.
    max_iter : int
        Maximum Newton iterations.
    max_strain : float
        Largest axial strain |T|/EA accepted.  A linear-elastic cable reaches any distance if
        pulled hard enough, so "the ends are farther apart than the stretched cable can reach"
        means a chord longer than ``L (1 + max_strain)`` or a solution strained beyond it.
        For an inextensible cable (EA = inf) the chord must be shorter than L.

    Returns
    -------
    TetherSolution

    Raises
    ------
    TetherError
        Ends unreachable, bad arguments, or Newton did not converge (the message says what to
        try).

    Notes
    -----
    Zero horizontal span (boat straight above the ROV) is solved as a 1-D problem with a purely
    vertical force, avoiding the 0 * log(0) limit of the closed form.  The seabed and surface
    are not modelled: a slack cable hangs freely below both ends.
    """
    if not isinstance(cable, Cable):
        raise TetherError(f"cable must be a rovlab.model.tether.Cable (got {type(cable).__name__})")
    boat = _vec3("boat_ned", boat_ned)
    rov = _vec3("rov_ned", rov_ned)
    f = _vec3("f0", f0)
    if not (tol > 0.0 and math.isfinite(tol)):
        raise TetherError(f"tol must be a positive number (got {tol!r})")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise TetherError(f"max_iter must be a positive integer (got {max_iter!r})")
    if not (max_strain > 0.0 and math.isfinite(max_strain)):
        raise TetherError(f"max_strain must be a positive number (got {max_strain!r})")
    p = _Props(cable)
    delta = boat - rov
    dist = float(np.linalg.norm(delta))
    reach = p.L if p.inextensible else p.L * (1.0 + max_strain)
    if (p.inextensible and dist >= p.L * (1.0 - 1e-12)) or dist > reach:
        kind = "inextensible " if p.inextensible else ""
        raise TetherError(
            f"tether ends unreachable: boat and ROV are {dist:.6g} m apart but the {kind}cable is "
            f"{p.L:.6g} m long (reach {reach:.6g} m at max_strain = {max_strain:g}); move the ROV "
            "closer to the boat, use a longer cable, or (if that stretch is acceptable) raise "
            "max_strain"
        )
    tol_abs = tol * max(p.L, 1.0)
    horiz = math.hypot(delta[0], delta[1])
    if horiz <= 0.5 * tol_abs:
        # horizontal offset below the closure tolerance: the vertical solution already meets
        # it, and the general iteration would crawl along the log singularity at H = 0
        f, iters = _solve_vertical(float(delta[2]), p, tol_abs)
        rn = math.hypot(horiz, _chain(f, p)[0][2] - delta[2])
        ok = rn <= tol_abs
        status = "stalled"
    else:
        f, iters, rn, status = _newton(f, delta, p, tol_abs, int(max_iter))
        ok = status == "converged"
        if status == "stalled":
            # round-off defeated the line search (not expected for a convex problem): second
            # opinion from MINPACK's hybrid method, started from the best Newton iterate
            fun = lambda x: ((s := _chain(x, p, jac=True))[0] - delta, s[1])  # noqa: E731
            try:
                sol = optimize.root(fun, f, jac=True, method="hybr", tol=1e-14)
                rs = float(np.linalg.norm(fun(sol.x)[0]))
                if rs <= tol_abs:
                    f, rn, ok = np.asarray(sol.x, float), rs, True
                    iters += int(sol.nfev)
            except (ValueError, FloatingPointError, np.linalg.LinAlgError):
                pass
    if not ok:
        why = (f"ran out of iterations (max_iter = {max_iter})" if status == "max_iter" else
               f"line search stalled after {iters} iterations and MINPACK hybr also failed")
        raise TetherError(
            f"tether Newton iteration did not converge: {why}; closure error {rn:.3g} m, "
            f"tolerance {tol_abs:.3g} m, last end force {np.round(f, 4).tolist()} N; "
            "try a larger max_iter, a looser tol, an initial guess f0 from a nearby configuration, "
            "or check that the cable parameters are physical"
        )
    strain, tension = _strain(f, p)
    if strain > max_strain:
        raise TetherError(
            f"tether ends unreachable: boat and ROV are {dist:.6g} m apart and the {p.L:.6g} m "
            f"cable only spans that stretched by {strain:.3%} (tension "
            f"{tension:.4g} N), beyond max_strain = {max_strain:g}; move the ROV "
            "closer, use a longer cable, or raise max_strain if that stretch is acceptable"
        )
    f_boat = np.array([0.0, 0.0, p.W]) - f  # -T(L): equilibrium of the whole cable
    ro = lambda a: (a.setflags(write=False), a)[1]  # noqa: E731  (immutable result)
    return TetherSolution(
        force_on_rov=ro(np.array(f, float)),
        force_on_boat=ro(f_boat),
        iterations=int(iters),
        residual_norm=float(rn),
        boat_ned=ro(boat.copy()),
        rov_ned=ro(rov.copy()),
        cable=cable,
        max_strain=float(strain),
    )


# --------------------------------------------------------------------------------------------
# Independent planar cross-check
# --------------------------------------------------------------------------------------------


def planar_catenary(
    span: float,
    drop: float,
    length: float,
    w: float,
    EA: float,
    *,
    tol: float = 1e-12,
    max_iter: int = 100,
) -> tuple[float, float]:
    """Planar elastic catenary without seabed contact (FAST/MoorPy "profile type 1" equations).

    Written independently of :func:`solve_tether` (different unknowns, equations and initial
    guess) so that the two can check each other.  End A is the lower/"anchor" end (the ROV),
    end B the upper/"fairlead" end (the boat).  With H the horizontal tension and V the vertical
    tension at B::

        span = (H/w) [asinh(V/H) - asinh((V - wL)/H)] + H L / EA
        drop = (H/w) [sqrt(1 + (V/H)^2) - sqrt(1 + ((V - wL)/H)^2)] + (V L - w L^2/2) / EA

    solved for (H, V) by Newton's method with the analytic Jacobian and a backtracking line
    search on the residual norm.

    Parameters
    ----------
    span : float
        Horizontal distance between the ends (m), > 0.
    drop : float
        How far end A lies below end B (m); negative if A is above B.
    length : float
        Unstretched length L (m).
    w : float
        Weight per unit length (N/m), > 0.
    EA : float
        Axial stiffness (N); ``math.inf`` for an inextensible cable.
    tol : float
        Residual tolerance relative to L.
    max_iter : int

    Returns
    -------
    H : float
        Horizontal tension (N), the same everywhere along the cable.  The cable pulls each end
        horizontally towards the other with H.
    V : float
        Vertical tension at end B (N): the cable pulls B down by V.  At end A the cable pulls
        up by ``V - w L`` (down if negative).

    Raises
    ------
    TetherError
        Bad arguments, chord not shorter than the inextensible length, or no convergence.
    """
    for name, v in (("length", length), ("w", w)):
        number = isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
        if not (number and math.isfinite(v) and v > 0):
            raise TetherError(f"planar_catenary: {name} must be positive and finite (got {v!r})")
    if not (math.isfinite(span) and span > 0.0):
        raise TetherError(f"planar_catenary: span must be > 0 (got {span!r}); for a vertical "
                          "cable use solve_tether, which handles that case")
    if not math.isfinite(drop):
        raise TetherError(f"planar_catenary: drop must be finite (got {drop!r})")
    if not EA > 0.0:
        raise TetherError(f"planar_catenary: EA must be positive (got {EA!r})")
    L = float(length)
    c = 0.0 if math.isinf(EA) else L / EA
    chord = math.hypot(span, drop)
    if c == 0.0 and chord >= L:
        raise TetherError(f"planar_catenary: chord {chord:.6g} m is not shorter than the "
                          f"inextensible length {L:.6g} m; give a finite EA or a longer cable")

    def res(H, V):
        q1, q2 = V / H, (V - w * L) / H
        s1, s2 = math.sqrt(1 + q1 * q1), math.sqrt(1 + q2 * q2)
        rx = H / w * (math.asinh(q1) - math.asinh(q2)) + H * c - span
        rz = H / w * (s1 - s2) + (V * L - 0.5 * w * L * L) / EA - drop  # x / inf = 0
        jxh = (math.asinh(q1) - math.asinh(q2) - q1 / s1 + q2 / s2) / w + c
        jxv = (1 / s1 - 1 / s2) / w
        jzv = (q1 / s1 - q2 / s2) / w + c
        return np.array([rx, rz]), np.array([[jxh, jxv], [jxv, jzv]])

    # Peyrot & Goulois (1979) starting point: catenary parameter lambda from the chord/length
    if chord >= L:
        lam = 0.2
    else:
        lam = math.sqrt(3.0 * ((L * L - drop * drop) / (span * span) - 1.0))
    H = max(abs(w * span / (2.0 * lam)), 1e-6 * w * L)
    V = 0.5 * w * (drop / math.tanh(lam) + L)
    r, J = res(H, V)
    rn = float(np.linalg.norm(r))
    for _ in range(max_iter):
        if rn <= tol * L:
            return float(H), float(V)
        step = np.linalg.solve(J, -r)
        a = 1.0
        while a > 1e-12:
            Hn, Vn = H + a * step[0], V + a * step[1]
            if Hn > 0.0:  # H must stay positive for the equations to hold
                rnew, Jnew = res(Hn, Vn)
                rnn = float(np.linalg.norm(rnew))
                if rnn < (1.0 - 1e-4 * a) * rn or rnn <= tol * L:
                    break
            a *= 0.5
        else:
            break
        H, V, r, J, rn = Hn, Vn, rnew, Jnew, rnn
    if rn <= tol * L:
        return float(H), float(V)
    raise TetherError(f"planar_catenary: Newton did not converge (residual {rn:.3g} m); try a "
                      "larger max_iter or a looser tol")


# --------------------------------------------------------------------------------------------
# Cubic drift fit ([001] eq 41-42)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TetherFit:
    """Cubic fit of the tether force on the ROV against boat drift ([001] eq 41-42).

    ``F(d) = C + D [d, d^2, d^3]`` with ``D = Dx`` for drift in x and ``Dy`` for drift in y.

    Attributes
    ----------
    C : ndarray, shape (3,)
        Zero-drift force on the ROV, NED (N); the shared bias of both fits.
    Dx, Dy : ndarray, shape (3, 3)
        Columns multiply d, d^2, d^3 (N/m, N/m^2, N/m^3).
    drifts : ndarray, shape (m,)
        Sampled drifts (m).
    forces_x, forces_y : ndarray, shape (m, 3)
        Solved force on the ROV at each drift in x / in y (N).
    max_error : float
        Largest absolute component error of the fit over all samples (N).
    rov_depth : float
        ROV depth below the boat used for the samples (m).
    """

    C: np.ndarray
    Dx: np.ndarray
    Dy: np.ndarray
    drifts: np.ndarray
    forces_x: np.ndarray
    forces_y: np.ndarray
    max_error: float
    rov_depth: float

    def force(self, dx: ArrayLike, dy: ArrayLike = 0.0) -> np.ndarray:
        """Fitted force on the ROV for boat drift ``(dx, dy)`` (m), NED (N).

        ``C + Dx [dx, dx^2, dx^3] + Dy [dy, dy^2, dy^3]``; array inputs broadcast and give shape
        ``(..., 3)``.  Adding the x and y drift effects is an assumption of [001] eq 41-42 (the
        fits are made for one drift direction at a time; the catenary is not additive, so a
        combined drift is approximate), and the cubic is only meant inside the sampled drift
        range.
        """
        dx = np.asarray(dx, float)
        dy = np.asarray(dy, float)
        bx = np.stack([dx, dx**2, dx**3], axis=-1)
        by = np.stack([dy, dy**2, dy**3], axis=-1)
        return self.C + bx @ self.Dx.T + by @ self.Dy.T

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(C, Dx, Dy)`` as fresh contiguous float64 arrays (for compiled kernels)."""
        return tuple(np.ascontiguousarray(a, dtype=np.float64).copy() for a in (self.C, self.Dx,
                                                                                 self.Dy))


def fit_tether_cubic(
    cable: Cable,
    rov_depth: float = 100.0,
    drifts: ArrayLike | None = None,
    f0: ArrayLike = PAPER_F0,
    *,
    max_strain: float = 0.01,
) -> TetherFit:
    """Regenerate the cubic tether-force fit of [001] eq 41-42.

    The ROV is held at ``(0, 0, rov_depth)`` and the boat drifts to ``(d, 0, 0)`` and, separately,
    ``(0, d, 0)``; the static force on the ROV is solved at every drift (:func:`solve_tether`)
    and ``F - C = D [d, d^2, d^3]`` is fitted by least squares for each direction, with the
    shared bias ``C`` fixed to the zero-drift force.

    Parameters
    ----------
    cable : Cable
    rov_depth : float
        ROV depth below the boat (m).  [001] does not give it; 100 m (the "current operating depth"
        of the RRC ROV in the companion paper [000]) is an assumption.
    drifts : array_like or None
        Drift samples (m); None means ``np.linspace(0, 20, 21)`` (the 0..20 m of [001]).  At
        least three distinct non-zero values.
    f0 : array_like, shape (3,)
        Initial guess for the first solve; later solves start from the previous drift's
        solution (continuation), which only speeds things up.
    max_strain : float
        Passed to :func:`solve_tether`.

    Returns
    -------
    TetherFit
    """
    d = np.linspace(0.0, 20.0, 21) if drifts is None else np.asarray(drifts, dtype=float).ravel()
    if d.size == 0 or not np.all(np.isfinite(d)):
        raise TetherError(f"drifts must be finite numbers in m (got {drifts!r})")
    if np.unique(d[d != 0.0]).size < 3:
        raise TetherError("drifts need at least three distinct non-zero values to fit a cubic "
                          f"(got {d.tolist()})")
    if not (math.isfinite(rov_depth) and rov_depth > 0.0):
        raise TetherError(f"rov_depth must be a positive depth in m (got {rov_depth!r})")
    rov = np.array([0.0, 0.0, float(rov_depth)])
    zero = solve_tether((0.0, 0.0, 0.0), rov, cable, f0, max_strain=max_strain)
    C = zero.force_on_rov.copy()
    order = np.argsort(np.abs(d), kind="stable")
    basis = np.column_stack([d, d**2, d**3])

    def sweep(axis: int) -> np.ndarray:
        out = np.empty((d.size, 3))
        guess = np.asarray(f0, float)
        for i in order:
            boat = np.zeros(3)
            boat[axis] = d[i]
            sol = solve_tether(boat, rov, cable, guess, max_strain=max_strain)
            out[i] = sol.force_on_rov
            guess = sol.force_on_rov
        return out

    Fx, Fy = sweep(0), sweep(1)
    Dx = np.linalg.lstsq(basis, Fx - C, rcond=None)[0].T
    Dy = np.linalg.lstsq(basis, Fy - C, rcond=None)[0].T
    err = max(float(np.max(np.abs(C + basis @ Dx.T - Fx))),
              float(np.max(np.abs(C + basis @ Dy.T - Fy))))
    return TetherFit(C=C, Dx=Dx, Dy=Dy, drifts=d.copy(), forces_x=Fx, forces_y=Fy,
                     max_error=err, rov_depth=float(rov_depth))


# --------------------------------------------------------------------------------------------
# Body-frame wrench
# --------------------------------------------------------------------------------------------


def tether_wrench_body(
    force_ned: ArrayLike, R_nb: ArrayLike, r_attach_body: ArrayLike
) -> np.ndarray:
    """Generalised force of the tether on the ROV in BODY (Fossen 2021, tau = [f_b; r x f_b]).

    Parameters
    ----------
    force_ned : array_like, shape (3,)
        Tether force on the ROV in NED (N), e.g. ``TetherSolution.force_on_rov``.
    R_nb : array_like, shape (3, 3)
        Rotation matrix from BODY to NED (``rzyx(phi, theta, psi)``).
    r_attach_body : array_like, shape (3,)
        Tether attachment point relative to the body origin, BODY axes (m).

    Returns
    -------
    ndarray, shape (6,)
        ``[R^T f; r_att x R^T f]`` (N, N m).
    """
    f = _vec3("force_ned", force_ned)
    r = _vec3("r_attach_body", r_attach_body)
    R = np.asarray(R_nb, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise TetherError(f"R_nb must be a finite 3x3 rotation matrix (got shape {R.shape})")
    fb = R.T @ f  # NED -> BODY
    return np.concatenate([fb, np.cross(r, fb)])
