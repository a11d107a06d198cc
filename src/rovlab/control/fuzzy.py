"""Fuzzy PD (Mamdani) per channel, compiled to a lookup table with bilinear interpolation.

Inputs are the error ``e = r - y`` and its rate ``de``, normalised by the scaling gains,
``e_n = Ke e`` and ``de_n = Kde de`` and clipped to the universe [-1, 1]; the output is
``u = Ku u_n`` with ``u_n`` in [-1, 1].  Each universe carries ``n_sets`` (odd) triangular sets
with peaks evenly spaced on [-1, 1] and half-width ``h = 2 / (n_sets - 1)`` (neighbours cross at
membership 1/2, memberships sum to one); the edge sets are triangles centred on the universe edge,
so only their inner half lies in the universe.  Inference is Mamdani's (Mamdani 1974; Mamdani &
Assilian 1975): AND = min, implication = min (clipping), aggregation = max, centroid
defuzzification.

Rule base (``n_sets = 5``): the classic diagonal PD table (MacVicar-Whelan 1976), output index
``clip(i + j - 2, 0, 4)`` for error index i and rate index j:

    ======== ==== ==== ==== ==== ====
    de \\ e   NB   NS   ZE   PS   PB
    ======== ==== ==== ==== ==== ====
    NB       NB   NB   NB   NS   ZE
    NS       NB   NB   NS   ZE   PS
    ZE       NB   NS   ZE   PS   PB
    PS       NS   ZE   PS   PB   PB
    PB       ZE   PS   PB   PB   PB
    ======== ==== ==== ==== ==== ====

(``n_sets = 3`` and 7 follow the same diagonal rule with labels N ZE P and NB NM NS ZE PS PM PB.)

Shape of the surface (checked in the tests): odd, ``u_n(-e, -de) = -u_n(e, de)``; strictly
increasing along the diagonal and along each axis through the origin while the firing rules have
different consequents (``|e_n|, |de_n| <= 1/2`` for 5 sets); bounded by the centroid of the
half edge set, ``|u_n| <= 1 - h/3`` (5/6 for 5 sets), reached at the corners.  Where every firing
rule has the same edge consequent (the corners) min-max-centroid inference is *not* monotone: the
clipping level changes the centroid of the clipped edge set, a ripple of up to h/18 (0.028 for
5 sets) in u_n between 5/6 - h/18 and 5/6.

Compilation.  scikit-fuzzy's ``ControlSystemSimulation`` takes about 25 ms per (e, de) evaluation
(measured with its cache off; the table lookup takes microseconds), far too slow for a loop that
runs thousands of samples.  :meth:`FuzzyPDDesign.design` therefore evaluates the rule
base once on a ``resolution x resolution`` grid of (e_n, de_n) and the controller interpolates
that table bilinearly.  The grid values are computed by an exact vectorised Mamdani evaluation
(memberships from ``skfuzzy.trimf``; the aggregated output set is piecewise linear, so its centroid
is computed exactly from its breakpoints: set peaks, crossings of neighbouring sets, and the points
where each set's flanks reach its own and its neighbours' activation levels).  It agrees with
``skfuzzy.control.ControlSystemSimulation`` up to skfuzzy's sampling of the output universe
(~1e-5 with the default universe, ~1e-6 with 2001 points; checked in the tests);
``compiler="skfuzzy"`` builds the table with scikit-fuzzy itself instead (about 10 s at the
default resolution, against about 0.1 s).  The only approximation left in the loop is bilinear
interpolation between grid points (about 1e-3 at the default 201 x 201, first order in the grid
step because the surface has kinks off the grid); choose ``resolution - 1`` a multiple of
``n_sets - 1`` so that the set breakpoints lie on the grid.  The table is symmetrised, ``T(-e, -de) = -T(e, de)``, to remove
round-off.  `fuzzy_kernel_step` runs the same step (measured rate) compiled with numba, the table
in its parameter vector, for the simulator's compiled loop.

Steady-state error.  A fuzzy PD is a static map ``u = Ku f(Ke e, Kde de)`` with ``f(0, 0) = 0``
and no integral action.  In steady state de = 0, so any constant force the plant needs at the set
point (drag at a velocity set point, a current, net buoyancy, tether pull) can only come from a
persistent error ``e_ss = f^-1(u_ss / Ku, 0) / Ke``, as with a P controller; and since ``|u| <=
Ku (1 - h/3)`` a demand beyond that cannot be met at all.  This is the likely explanation of the
~50 % steady-state error paper 000 reports for its fuzzy controller on the velocity loops; rovlab
does not tune the gains to reproduce that number.

References
----------
E. H. Mamdani, "Application of fuzzy algorithms for control of simple dynamic plant",
Proc. IEE 121(12), 1974.  E. H. Mamdani and S. Assilian, "An experiment in linguistic synthesis
with a fuzzy logic controller", Int. J. Man-Machine Studies 7(1), 1975.
P. J. MacVicar-Whelan, "Fuzzy sets for man-machine interaction", Int. J. Man-Machine Studies
8(6), 1976 (the diagonal PD rule table).
K. M. Passino and S. Yurkovich, *Fuzzy Control*, Addison-Wesley, 1998, ch. 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from rovlab.control._compiled import np_clip

from rovlab.control.pid import _FilteredDerivative
from rovlab._validate import as_vector, channel_count, check_choice, check_dt, per_channel
from rovlab.control.base import Design
from rovlab.control.tuning import fill_from_rule, is_vehicle_plant
from rovlab.control.vehicle_channels import on_vehicle
from rovlab.errors import InputError

__all__ = ["FuzzyPDDesign", "FuzzyPDController", "rule_table", "set_labels",
           "fuzzy_pd_control_system", "compile_table", "fuzzy_rule", "origin_slopes"]

_NAMED_LABELS = {3: ("N", "ZE", "P"), 5: ("NB", "NS", "ZE", "PS", "PB"),
                 7: ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")}


def _skfuzzy():
    try:
        import skfuzzy
        from skfuzzy import control
    except ImportError as exc:  # a dependency; guarded for broken environments
        raise ImportError("the fuzzy controller needs scikit-fuzzy and networkx: "
                          "pip install scikit-fuzzy, a dependency of rovlab") from exc
    return skfuzzy, control


def _check_n_sets(n_sets) -> int:
    if (isinstance(n_sets, bool) or not isinstance(n_sets, (int, np.integer)) or n_sets < 3
            or n_sets % 2 == 0):
        raise InputError(f"FuzzyPDDesign: n_sets must be an odd integer >= 3 (got {n_sets!r})")
    return int(n_sets)


def set_labels(n_sets: int = 5) -> tuple[str, ...]:
    """Linguistic labels of the ``n_sets`` sets, negative to positive (NB NS ZE PS PB for 5)."""
    n_sets = _check_n_sets(n_sets)
    if n_sets in _NAMED_LABELS:
        return _NAMED_LABELS[n_sets]
    c = (n_sets - 1) // 2
    return tuple([f"N{c - i}" for i in range(c)] + ["ZE"] + [f"P{i + 1}" for i in range(c)])


def _rule_indices(n_sets: int) -> np.ndarray:
    """Output set index R[i, j] for error set i and rate set j: the diagonal PD rule."""
    i = np.arange(n_sets)
    return np.clip(i[:, None] + i[None, :] - (n_sets - 1) // 2, 0, n_sets - 1)


def rule_table(n_sets: int = 5) -> list[list[str]]:
    """The rule base as labels, ``table[j][i]`` = output for error set i and rate set j
    (rows: de, columns: e, as printed in the module docstring)."""
    lab = set_labels(n_sets)
    R = _rule_indices(n_sets)
    return [[lab[R[i, j]] for i in range(n_sets)] for j in range(n_sets)]


def _peaks(n_sets: int) -> tuple[np.ndarray, float]:
    peaks = np.linspace(-1.0, 1.0, n_sets)
    peaks = 0.5 * (peaks - peaks[::-1])      # exactly odd-symmetric
    return peaks, 2.0 / (n_sets - 1)


def fuzzy_pd_control_system(n_sets: int = 5, universe_points: int | None = None):
    """The same rule base as a ``skfuzzy.control.ControlSystem`` (inputs ``e``, ``de``, output
    ``u``, universes [-1, 1]).  Slow per call; used to cross-check the compiled table.

    Parameters
    ----------
    n_sets : odd int
    universe_points : int, optional
        Samples of each universe (default ``50 (n_sets - 1) + 1``, which holds every breakpoint).
    """
    fuzz, ctrl = _skfuzzy()
    n_sets = _check_n_sets(n_sets)
    npts = 50 * (n_sets - 1) + 1 if universe_points is None else int(universe_points)
    U = np.linspace(-1.0, 1.0, npts)
    peaks, h = _peaks(n_sets)
    lab = set_labels(n_sets)
    e = ctrl.Antecedent(U, "e")
    de = ctrl.Antecedent(U, "de")
    u = ctrl.Consequent(U, "u", defuzzify_method="centroid")
    for var in (e, de, u):
        for k, name in enumerate(lab):
            var[name] = fuzz.trimf(U, [peaks[k] - h, peaks[k], peaks[k] + h])
    R = _rule_indices(n_sets)
    rules = [ctrl.Rule(e[lab[i]] & de[lab[j]], u[lab[R[i, j]]])
             for i in range(n_sets) for j in range(n_sets)]
    return ctrl.ControlSystem(rules)


def _mamdani_exact(en: np.ndarray, dn: np.ndarray, n_sets: int) -> np.ndarray:
    """Exact Mamdani min-max-centroid output of the diagonal rule base at points (en, dn)."""
    fuzz, _ = _skfuzzy()
    peaks, h = _peaks(n_sets)
    en = np.clip(np.ravel(en), -1.0, 1.0)
    dn = np.clip(np.ravel(dn), -1.0, 1.0)
    N = en.size
    mu_e = np.column_stack([fuzz.trimf(en, [p - h, p, p + h]) for p in peaks])
    mu_d = np.column_stack([fuzz.trimf(dn, [p - h, p, p + h]) for p in peaks])
    R = _rule_indices(n_sets)
    W = np.zeros((N, n_sets))                 # activation of each output set
    for i in range(n_sets):
        for j in range(n_sets):
            k = R[i, j]
            np.maximum(W[:, k], np.minimum(mu_e[:, i], mu_d[:, j]), out=W[:, k])
    # breakpoints of the aggregated set: fixed ones, and where set k's flanks reach the
    # activation of k and of its neighbours (the clipped tops of two neighbours cross there)
    fixed = np.union1d(peaks, 0.5 * (peaks[:-1] + peaks[1:]))
    pts = [np.broadcast_to(fixed, (N, fixed.size))]
    for k in range(n_sets):
        for m in (k - 1, k, k + 1):
            if 0 <= m < n_sets:
                off = (1.0 - W[:, m]) * h
                pts.append((peaks[k] - off)[:, None])
                pts.append((peaks[k] + off)[:, None])
    P = np.clip(np.concatenate(pts, axis=1), -1.0, 1.0)
    P.sort(axis=1)
    agg = np.zeros_like(P)
    for k in range(n_sets):
        tri = np.maximum(0.0, 1.0 - np.abs(P - peaks[k]) / h)
        np.maximum(agg, np.minimum(tri, W[:, k:k + 1]), out=agg)
    x1, x2 = P[:, :-1], P[:, 1:]
    y1, y2 = agg[:, :-1], agg[:, 1:]
    dx = x2 - x1
    area = 0.5 * dx * (y1 + y2)
    moment = 0.5 * dx * (x1 * (y1 + y2) + dx * (y1 + 2.0 * y2) / 3.0)
    return moment.sum(axis=1) / area.sum(axis=1)


def compile_table(n_sets: int = 5, resolution: int = 201, compiler: str = "vectorized"):
    """Evaluate the rule base on the (e_n, de_n) grid.

    Returns
    -------
    grid : (resolution,) array
        The common grid of both normalised inputs on [-1, 1].
    table : (resolution, resolution) array
        ``table[a, b]`` = normalised output at ``(e_n, de_n) = (grid[a], grid[b])``, odd-symmetric.
    """
    n_sets = _check_n_sets(n_sets)
    check_choice("FuzzyPDDesign", "compiler", compiler, ("vectorized", "skfuzzy"))
    g = np.linspace(-1.0, 1.0, resolution)
    g = 0.5 * (g - g[::-1])
    E, DE = np.meshgrid(g, g, indexing="ij")
    if compiler == "vectorized":
        T = _mamdani_exact(E, DE, n_sets).reshape(resolution, resolution)
    else:
        _, ctrl = _skfuzzy()
        sim = ctrl.ControlSystemSimulation(fuzzy_pd_control_system(n_sets))
        sim.input["e"] = E.ravel()
        sim.input["de"] = DE.ravel()
        sim.compute()
        T = np.asarray(sim.output["u"], float).reshape(resolution, resolution)
    T = 0.5 * (T - T[::-1, ::-1])
    return g, T


#: the scalar header of the compiled law's parameters: [n, dt, resolution, (resolution-1)/2,
#: integral (0/1), derivative of c r (0/1)]
_FUZZY_HEADER = 6
#: per-channel blocks of the compiled law's parameters: Ke, Kde, Ku, Ki, I_max, integral cap
#: I_max/Ki, c, and the rate filter's a and g
_FUZZY_BLOCKS = 9


def fuzzy_kernel_sizes(n: int, resolution: int) -> tuple[int, int]:
    """(memory, parameter) sizes of `fuzzy_kernel_step` for ``n`` channels and a
    ``resolution x resolution`` table: memory [integral (n) | filter past input (n) | filter
    output (n) | started]; parameters the header, the per-channel blocks and the table."""
    n, resolution = int(n), int(resolution)
    return 3 * n + 1, _FUZZY_HEADER + _FUZZY_BLOCKS * n + resolution * resolution


@njit(cache=True)
def fuzzy_kernel_step(t, y, r, ydot, mem, cpar, out):
    """Compiled `FuzzyPDController.step` with a measured rate (``measurement_rate=True``); the
    same operations in the same order, the table interpolated as `FuzzyPDController._interp`
    (its per-cell bilinear coefficients formed from the four corners as the controller forms
    them once).

    cpar = [n, dt, res, (res - 1)/2, integral (0/1), c_any (0/1) | Ke (n) | Kde (n) | Ku (n) |
    Ki (n) | I_max (n, may be inf) | cap = I_max/Ki or 0 (n) | c (n) | a (n) | g (n) |
    table (res*res, row-major: [a, b] at (e_n, de_n) = (grid[a], grid[b]))], the grid
    ``linspace(-1, 1, res)`` implied;
    mem = [integral of e (n) | rate filter: past input (n), output (n) | started (0/1)]
    (all zero at reset).  ``out`` (n,) receives u.
    """
    n = int(cpar[0])
    dt = cpar[1]
    res = int(cpar[2])
    inv_step = cpar[3]
    has_i = cpar[4] > 0.5
    c_any = cpar[5] > 0.5
    h = _FUZZY_HEADER
    oKe, oKde, oKu, oKi, oIm, ocap, oc, oa, og = (h, h + n, h + 2 * n, h + 3 * n, h + 4 * n,
                                                  h + 5 * n, h + 6 * n, h + 7 * n, h + 8 * n)
    oT = h + 9 * n
    m = res - 1
    de = np.empty(n)
    if c_any:
        # the filtered derivative of c r (`rovlab.control.pid._FilteredDerivative`): the first
        # sample after reset takes the past equal to the present
        if mem[3 * n] == 0.0:
            for i in range(n):
                mem[n + i] = cpar[oc + i] * r[i]
            mem[3 * n] = 1.0
        for i in range(n):
            x = cpar[oc + i] * r[i]
            d = mem[2 * n + i] * cpar[oa + i] + (x - mem[n + i]) * cpar[og + i]
            mem[2 * n + i] = d
            mem[n + i] = x
            de[i] = d - ydot[i]
    else:
        for i in range(n):
            de[i] = -ydot[i]
    for i in range(n):
        e = r[i] - y[i]
        integ = 0.0
        if has_i:
            # the term from the integral before this sample's update (forward Euler)
            integ = np_clip(cpar[oKi + i] * mem[i], -cpar[oIm + i], cpar[oIm + i])
            inc = dt * e if abs(cpar[oKe + i] * e) < 1.0 else 0.0
            cap = cpar[ocap + i]
            mem[i] = np_clip(mem[i] + inc, -cap, cap)
        en = np_clip(e * cpar[oKe + i], -1.0, 1.0)
        dn = np_clip(de[i] * cpar[oKde + i], -1.0, 1.0)
        # bilinear in cell (ie, id): u = c0 + c1 fe + fd (c2 + c3 fe)
        pe = (en + 1.0) * inv_step
        pd = (dn + 1.0) * inv_step
        ie = min(int(pe), m - 1)
        id_ = min(int(pd), m - 1)
        fe = pe - ie
        fd = pd - id_
        k00 = oT + ie * res + id_
        t00 = cpar[k00]
        t01 = cpar[k00 + 1]
        t10 = cpar[k00 + res]
        t11 = cpar[k00 + res + 1]
        c1 = t10 - t00
        c2 = t01 - t00
        c3 = t11 - t10 - t01 + t00
        u = t00 + fe * c1 + fd * (c2 + fe * c3)
        u = u * cpar[oKu + i]
        if has_i:
            u = u + integ
        out[i] = u


class FuzzyPDController:
    """Per-channel fuzzy PD running the compiled table (see module docstring).

    Attributes
    ----------
    Ke, Kde, Ku : (n,) arrays
        Scaling gains.
    grid, table : arrays
        The compiled normalised surface (shared by all channels).
    """

    output_kind = "tau_c"  # the per-channel command; the integration maps channels to DOFs

    def __init__(self, *, Ke, Kde, Ku, grid, table, dt, c, Tf, measurement_rate, n_sets,
                 Ki=None, I_max=None):
        self.n = Ke.size
        self.Ke, self.Kde, self.Ku = Ke, Kde, Ku
        self.Ki = np.zeros(self.n) if Ki is None else Ki
        self.I_max = np.full(self.n, np.inf) if I_max is None else I_max
        self._has_i = bool(np.any(self.Ki > 0))
        self._I = np.zeros(self.n)
        self.grid, self.table = grid, table
        self.dt = dt
        self.n_sets = n_sets
        self.measurement_rate = measurement_rate
        self.name = "fuzzy-pd+i" if self._has_i else "fuzzy-pd"
        self.c = c
        self._c_any = bool(np.any(c != 0.0))
        self._res = grid.size
        # bilinear coefficients per cell, so the loop gathers one row instead of four corners
        t00, t01, t10, t11 = table[:-1, :-1], table[:-1, 1:], table[1:, :-1], table[1:, 1:]
        self._coef = np.ascontiguousarray(
            np.stack([t00, t10 - t00, t01 - t00, t11 - t10 - t01 + t00], axis=-1).reshape(-1, 4))
        self._inv_step = (self._res - 1) / 2.0
        self._diff = _FilteredDerivative(self.n, dt, Tf, "backward-euler")
        n = self.n
        self._e = np.zeros(n)
        self._de = np.zeros(n)
        self._x = np.zeros(n)

    def kernel_parameters(self) -> np.ndarray:
        """The law as `fuzzy_kernel_step`'s parameters (`fuzzy_kernel_sizes`), the table included.

        Raises
        ------
        NotImplementedError
            A controller that differentiates the error itself (``measurement_rate=False``).
        """
        if not self.measurement_rate:
            raise NotImplementedError("FuzzyPDController.kernel_parameters: the compiled law "
                                      "takes the measured rate (measurement_rate=True)")
        n, res = self.n, self._res
        par = np.zeros(fuzzy_kernel_sizes(n, res)[1])
        par[0:_FUZZY_HEADER] = (n, self.dt, res, self._inv_step, 1.0 if self._has_i else 0.0,
                                1.0 if self._c_any else 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            cap = np.where(self.Ki > 0, self.I_max / self.Ki, 0.0)
        o = _FUZZY_HEADER
        for block in (self.Ke, self.Kde, self.Ku, self.Ki, self.I_max, cap, self.c,
                      self._diff.a, self._diff.g):
            par[o:o + n] = block
            o += n
        par[o:] = np.asarray(self.table, float).ravel()
        return par

    def kernel_memory(self) -> np.ndarray:
        """`fuzzy_kernel_step`'s memory in the reset state (all zero: integral, rate filter,
        not started)."""
        return np.zeros(fuzzy_kernel_sizes(self.n, self._res)[0])

    def reset(self) -> None:
        """Clear the rate estimate and the integral."""
        self._diff.reset()
        self._I[:] = 0.0

    def surface(self, en, den) -> np.ndarray:
        """Normalised output u_n at normalised inputs (any matching shapes), interpolated."""
        en = np.clip(np.asarray(en, float), -1.0, 1.0)
        den = np.clip(np.asarray(den, float), -1.0, 1.0)
        return self._interp(en, den)

    def _interp(self, en, den):
        # u = c0 + c1 fe + fd (c2 + c3 fe) in cell (ie, id): one gather per call
        m = self._res - 1
        pe = (en + 1.0) * self._inv_step
        pd = (den + 1.0) * self._inv_step
        ie = np.minimum(pe.astype(np.intp), m - 1)     # pe >= 0, so astype floors
        id_ = np.minimum(pd.astype(np.intp), m - 1)
        fe = pe - ie
        fd = pd - id_
        C = self._coef[ie * m + id_]
        return C[..., 0] + fe * C[..., 1] + fd * (C[..., 2] + fe * C[..., 3])

    def step(self, t: float, y, r, ydot=None) -> np.ndarray:
        """One sample: ``u = Ku f(Ke e, Kde de)`` with ``e = r - y``.

        ``ydot`` is the measured rate of y (required with ``measurement_rate=True``, refused
        otherwise); then ``de = c rdot_f - ydot``.
        """
        own = "FuzzyPDController"
        n = self.n
        y = as_vector(own, "y", y, n)
        r = as_vector(own, "r", r, n)
        e, de, x = self._e, self._de, self._x
        np.subtract(r, y, out=e)
        if self.measurement_rate:
            if ydot is None:
                raise InputError(f"{own}.step: designed with measurement_rate=True; pass ydot")
            ydot = as_vector(own, "ydot", ydot, n)
            if self._c_any:
                np.multiply(self.c, r, out=x)
                np.subtract(self._diff.update(x), ydot, out=de)
            else:
                np.negative(ydot, out=de)
        else:
            if ydot is not None:
                raise InputError(f"{own}.step: ydot given but the controller differentiates the "
                                 "error; design with measurement_rate=True to use a measured rate")
            np.multiply(self.c, r, out=x)
            x -= y
            np.copyto(de, self._diff.update(x))
        if self._has_i:
            # integral of the error inside the error universe (|Ke e| < 1), the term clamped to
            # I_max, updated after the output (forward Euler), as the PID's
            integ = np.clip(self.Ki * self._I, -self.I_max, self.I_max)
            inside = np.abs(self.Ke * e) < 1.0
            self._I += np.where(inside, self.dt * e, 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                cap = np.where(self.Ki > 0, self.I_max / self.Ki, 0.0)
            np.clip(self._I, -cap, cap, out=self._I)
        e *= self.Ke
        np.clip(e, -1.0, 1.0, out=e)
        de *= self.Kde
        np.clip(de, -1.0, 1.0, out=de)
        u = self._interp(e, de)
        u *= self.Ku
        if self._has_i:
            u += integ
        return u

    def __repr__(self) -> str:
        return (f"FuzzyPDController(n={self.n}, Ke={self.Ke}, Kde={self.Kde}, Ku={self.Ku}, "
                f"n_sets={self.n_sets}, resolution={self._res})")


def origin_slopes(table, grid) -> tuple[float, float]:
    """(d u_n / d e_n, d u_n / d de_n) of the compiled surface at the origin (central
    differences over one grid step): the fuzzy PD's small-signal P and D gains per unit Ku."""
    k = grid.size // 2
    h = grid[k + 1] - grid[k - 1]
    return float((table[k + 1, k] - table[k - 1, k]) / h), float((table[k, k + 1] - table[k, k - 1]) / h)


def fuzzy_rule(plant, dt, output_limit: float, slopes: tuple) -> dict:
    """Default scalings on a vehicle plant (`rovlab.control.tuning`): near the origin the fuzzy
    PD+I acts as the PID of the rule (`tuning.pid_pole_placement` at the position bandwidth w_p:
    K_p, K_i, K_d).  The full output is the force the thrusters deliver (``Ku = umax /
    output_limit``); the small-signal gains of the surface, ``du_n/de_n`` and ``du_n/dde_n`` at
    the origin (`origin_slopes`), then fix ``Ke = K_p / (Ku du_n/de_n)`` and
    ``Kde = K_d / (Ku du_n/dde_n)`` (K_d floored at m w_p, so that the rate universe stays
    finite), and ``Ki = K_i`` with its term clamped to umax."""
    from rovlab.control.tuning import bandwidths, demand_limits, pid_pole_placement

    d = plant.data
    lo, hi = demand_limits(plant)
    umax = np.minimum(-lo, hi)
    w = bandwidths(plant, dt).position
    Kp, Ki, Kd = pid_pole_placement(d.mass, d.damping, d.stiffness, w)
    Kd = np.maximum(Kd, d.mass * w)
    Ku = umax / output_limit
    return {"Ke": Kp / (Ku * slopes[0]), "Kde": Kd / (Ku * slopes[1]), "Ku": Ku, "Ki": Ki, "I_max": umax}


@dataclass
class FuzzyPDDesign(Design):
    """Design object for the compiled Mamdani fuzzy PD (see module docstring).

    Nothing is computed until :meth:`design`, which compiles the table and fills ``n_``,
    ``grid_``, ``table_`` and ``output_limit_`` (the largest |u_n|, ``1 - h/3``).

    Parameters
    ----------
    Ke, Kde : float or (n,)
        Input scaling gains (1/units of e, s/units of e), > 0: ``|e| >= 1/Ke`` saturates the
        error universe.
    Ku : float or (n,)
        Output scaling gain (units of u), > 0.
    dt : float
        Sample time (s), > 0, required (for the rate estimate).
    n_sets : odd int
        Sets per universe (5: NB NS ZE PS PB).
    resolution : int
        Grid points per input axis of the compiled table, >= n_sets.
    derivative_on : {"error", "measurement"}
        ``de`` is the rate of ``r - y`` (classic fuzzy PD) or of ``-y`` only.
    Tf : float or (n,), optional
        Filter time constant of the rate estimate (default 0: backward difference).
    measurement_rate : bool
        ``step`` takes the measured rate ``ydot``.
    compiler : {"vectorized", "skfuzzy"}
        How the table is evaluated (equal results; "skfuzzy" is seconds slower).
    Ki : None, float or (n,)
        Integral gain of a fuzzy PD+I (Mann, Hu & Gosine 1999: the PD table plus a parallel
        integral of the error), >= 0; None: 0, or `fuzzy_rule` on a vehicle plant.  Paper 000's
        fuzzy controller is the PD (Ki = 0), which is why it stops short under a current.
    I_max : None, float or (n,)
        Clamp of the integral term (default: unbounded, or the thrust on a vehicle plant).

    Designed on a vehicle plant the scalings left at None follow `fuzzy_rule` and
    ``controller_`` runs on the channels' body-frame errors.
    """

    Ke: object = None
    Kde: object = None
    Ku: object = None
    dt: float | None = None
    n_sets: int = 5
    resolution: int = 201
    derivative_on: str = "error"
    Tf: object = None
    measurement_rate: bool = False
    compiler: str = "vectorized"
    Ki: object = None
    I_max: object = None
    reference_model: object = None

    n_: int | None = field(default=None, init=False, repr=False)
    grid_: np.ndarray | None = field(default=None, init=False, repr=False)
    table_: np.ndarray | None = field(default=None, init=False, repr=False)
    output_limit_: float | None = field(default=None, init=False, repr=False)
    params_: dict | None = field(default=None, init=False, repr=False)
    law_: object = field(default=None, init=False, repr=False)
    controller_: object = field(default=None, init=False, repr=False)

    def design(self, plant=None) -> "FuzzyPDDesign":
        """Validate, compile the rule base and build the controller (``controller_``); returns self.

        Raises
        ------
        InputError
            Missing or non-positive scaling gains or dt, an even or too small n_sets, a
            resolution below n_sets, an unknown option.
        """
        own = "FuzzyPDDesign"
        dt = check_dt(own, self.dt)
        n_sets = _check_n_sets(self.n_sets)
        check_choice(own, "derivative_on", self.derivative_on, ("error", "measurement"))
        check_choice(own, "compiler", self.compiler, ("vectorized", "skfuzzy"))
        if (isinstance(self.resolution, bool) or not isinstance(self.resolution, (int, np.integer))
                or self.resolution < n_sets):
            raise InputError(f"{own}: resolution must be an integer >= n_sets = {n_sets} "
                             f"(got {self.resolution!r})")
        grid, table = compile_table(n_sets, int(self.resolution), self.compiler)
        _, h = _peaks(n_sets)
        out_lim = 1.0 - h / 3.0
        vehicle = is_vehicle_plant(plant)
        g = fill_from_rule({"Ke": self.Ke, "Kde": self.Kde, "Ku": self.Ku, "Ki": self.Ki,
                            "I_max": self.I_max}, plant,
                           lambda: fuzzy_rule(plant, dt, out_lim, origin_slopes(table, grid)))
        for name in ("Ke", "Kde", "Ku"):
            if g[name] is None:
                raise InputError(f"{own}: {name} is required")
        n = channel_count(own, plant.n if vehicle else plant,
                          {"Ke": g["Ke"], "Kde": g["Kde"], "Ku": g["Ku"], "Tf": self.Tf, "Ki": g["Ki"]})
        Ke = per_channel(own, "Ke", g["Ke"], n, lower=0.0, strict=True)
        Kde = per_channel(own, "Kde", g["Kde"], n, lower=0.0, strict=True)
        Ku = per_channel(own, "Ku", g["Ku"], n, lower=0.0, strict=True)
        Ki = per_channel(own, "Ki", 0.0 if g["Ki"] is None else g["Ki"], n, lower=0.0)
        I_max = per_channel(own, "I_max", np.inf if g["I_max"] is None else g["I_max"], n, lower=0.0,
                            strict=True, allow_inf=True)
        Tf = per_channel(own, "Tf", 0.0 if self.Tf is None else self.Tf, n, lower=0.0)
        c = np.full(n, 1.0 if self.derivative_on == "error" else 0.0)
        self.n_, self.grid_, self.table_, self.output_limit_ = n, grid, table, out_lim
        self.params_ = {"Ke": Ke, "Kde": Kde, "Ku": Ku, "Ki": Ki, "I_max": I_max}
        self.law_ = FuzzyPDController(Ke=Ke, Kde=Kde, Ku=Ku, grid=grid, table=table, dt=dt, c=c, Tf=Tf,
                                      measurement_rate=True if vehicle else bool(self.measurement_rate),
                                      n_sets=n_sets, Ki=Ki, I_max=I_max)
        self.controller_ = (on_vehicle(self.law_, plant, "fuzzy", reference_model=self.reference_model, dt=dt)
                            if vehicle else self.law_)
        return self
