"""Sliding-mode control with a boundary layer, per channel, for M xddot + n(x, xdot) = u + d.

Tracking error ``e = y - r`` (Slotine & Li's x~ = x - x_d).  The sliding surface is

    s = edot + lam e                               (Slotine & Li 1991, eq. 7.3 with n = 2)
    s = edot + 2 lam e + lam^2 int(e) dt           (``integral=True``: s = (d/dt + lam)^2 int e,
                                                    Slotine & Li sec. 7.1; Fossen 2021 ch. 16,
                                                    the integral SMC of PythonVehicleSimulator)

Writing ``s = ydot - v_r`` defines the reference velocity ``v_r`` and acceleration

    a_r = rddot - lam edot                         (standard)
    a_r = rddot - 2 lam edot - lam^2 e             (integral)

and the control law is the equivalent control plus a saturated switching term,

    u = u_eq - Kd s - K sat(s / phi),      u_eq = M_hat a_r + D_hat ydot   (linear model)
                                           u_eq = model(t, y, ydot, a_r)    (any model)

``Kd`` is the optional linear gain on s of Fossen's form (default 0, the pure Slotine-Li law).
With an exact model, ``M s_dot = d - Kd s - K sat(s/phi)``, so outside the layer
``d|s|/dt <= -(K - D_bar)/M = -eta`` for a disturbance bounded by ``D_bar`` (the sliding
condition, Slotine & Li eq. 7.5, with the inertia scaling: the reaching margin K - D_bar is a
force, eta a rate of change of s).  The layer ``|s| <= phi`` is reached within
``(|s(0)| - phi) / eta <= |s(0)| / eta`` (sec. 7.1) and is invariant; inside it the tracking error
of the standard surface obeys ``|e| <= phi / lam`` after the transient (sec. 7.2, the bound
``|x~^(i)| <= (2 lam)^i phi / lam^(n-1)`` with n = 2; for the integral surface, one order higher,
the bound on e is ``2 phi / lam``).  Replacing sign(s) by
sat(s/phi) trades that small error for the absence of chattering; as ``phi -> 0`` the command
switches between ``u_eq +- K`` every few samples.

Discrete-time notes (documented choices):

* the command is computed from the current sample and held (ZOH); the integral of e is forward
  Euler, updated after the command, and frozen while u saturates in the direction the integral
  would push further (conditional integration, as for the PID);
* inside the layer the loop is linear with gain ``K / phi``; the sampled loop is stable only if
  ``dt (Kd + K/phi) / M < 2``.  A thinner layer is allowed (that is how chattering is shown) but
  logged as a warning;
* without ``measurement_rate`` the rate is the filtered backward difference of y (``Tf``, 0 = plain
  difference); the reference rate and acceleration are zero (set-point regulation) unless the
  caller passes ``rdot`` / ``rddot``;
* `smc_kernel_step` is the same law compiled (numba) for the simulator's compiled loop, for the
  case the vehicle designs use: measured rate, linear model M, D, ``rdot = rddot = 0``.

References
----------
J.-J. E. Slotine and W. Li, *Applied Nonlinear Control*, Prentice Hall, 1991, ch. 7
(eq. 7.3 surface, eq. 7.5 sliding condition, sec. 7.1 reaching time and error bounds, sec. 7.2
boundary layer).
T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., Wiley, 2021,
ch. 16 (sliding-mode control; integral SMC, eq. 16.479 as cited in PythonVehicleSimulator).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from rovlab.control._compiled import np_clip

from rovlab.control.pid import _FilteredDerivative
from rovlab._validate import as_vector, channel_count, check_dt, per_channel
from rovlab.control.base import Design
from rovlab.control.tuning import fill_from_rule, is_vehicle_plant
from rovlab.control.vehicle_channels import on_vehicle
from rovlab.errors import DesignError, InputError

__all__ = ["SlidingModeDesign", "SlidingModeController", "smc_rule", "smc_kernel_step",
           "smc_kernel_sizes"]

_log = logging.getLogger("rovlab")

#: size of the scalar header of the compiled law's parameters [n, dt, integral, diagonal]; the
#: per-channel blocks and the model follow (`smc_kernel_step`)
_SMC_HEADER = 4


def smc_kernel_sizes(n: int) -> tuple[int, int]:
    """(memory, parameter) sizes of `smc_kernel_step` for ``n`` channels: the memory is the
    integral of e (n); the parameters a header [n, dt, integral, diagonal], six per-channel
    blocks and the model matrices M, D (n x n each, row-major)."""
    n = int(n)
    return n, _SMC_HEADER + 6 * n + 2 * n * n


@njit(cache=True)
def smc_kernel_step(t, y, r, ydot, mem, cpar, out):
    """Compiled `SlidingModeController.step` with a measured rate (``measurement_rate=True``,
    ``rdot = rddot = 0``), the linear model M, D; the same operations in the same order.

    cpar = [n, dt, integral (0/1), diagonal (0/1) | 2 lam or lam (n) | lam^2 or 0 (n) |
    1/phi (n) | K (n) | Kd (n) | umax (n, may be inf) | M (n*n, row-major) | D (n*n)];
    mem = [int(e) dt (n)] (zero at reset).  ``out`` (n,) receives u.
    """
    n = int(cpar[0])
    dt = cpar[1]
    integral = cpar[2] > 0.5
    diag = cpar[3] > 0.5
    o2l = _SMC_HEADER
    ol2 = o2l + n
    oip = ol2 + n
    oK = oip + n
    oKd = oK + n
    oum = oKd + n
    oM = oum + n
    oD = oM + n * n
    e = np.empty(n)
    sv = np.empty(n)
    ar = np.empty(n)
    for i in range(n):
        ei = y[i] - r[i]
        e[i] = ei
        # s = ed + (2) lam e (+ lam^2 z);  a_r = -(2) lam ed (- lam^2 e)
        s = cpar[o2l + i] * ei
        s = s + ydot[i]
        sv[i] = s + cpar[ol2 + i] * mem[i]
        a = -(cpar[o2l + i] * ydot[i])
        ar[i] = a - cpar[ol2 + i] * ei
    for i in range(n):
        s = sv[i]
        if diag:
            uc = cpar[oM + i * n + i] * ar[i]
            uc = uc + cpar[oD + i * n + i] * ydot[i]
        else:
            acc = 0.0
            for j in range(n):
                acc += cpar[oM + i * n + j] * ar[j]
            acc2 = 0.0
            for j in range(n):
                acc2 += cpar[oD + i * n + j] * ydot[j]
            uc = acc + acc2
        uc = uc - cpar[oKd + i] * s
        # switching term on the boundary layer: K sat(s / phi)
        sw = np_clip(s * cpar[oip + i], -1.0, 1.0)
        sw = sw * cpar[oK + i]
        uc = uc - sw
        umax = cpar[oum + i]
        u = np_clip(uc, -umax, umax)
        out[i] = u
        if integral:
            # conditional integration: freeze z where it would push u further into saturation
            dz = dt * e[i]
            if (uc - u) * e[i] < 0.0:
                dz = 0.0
            mem[i] = mem[i] + dz


class SlidingModeController:
    """Per-channel boundary-layer SMC produced by :meth:`SlidingModeDesign.design`.

    Attributes
    ----------
    lam, K, phi, Kd, umax : (n,) arrays
    M, D : (n,) arrays (diagonal model) or (n, n) arrays, or None with a model callable
    sigma : (n,) array
        The sliding variable s of the last step (read-only view).
    """

    output_kind = "tau_c"  # the per-channel command; the integration maps channels to DOFs

    def __init__(self, *, lam, K, phi, Kd, umax, M, D, model, dt, integral, Tf,
                 measurement_rate):
        self.n = lam.size
        self.lam, self.K, self.phi, self.Kd, self.umax = lam, K, phi, Kd, umax
        self.M, self.D, self.model = M, D, model
        self.dt = dt
        self.integral = integral
        self.measurement_rate = measurement_rate
        self.name = "integral-smc" if integral else "smc"
        self._diag = M is not None and M.ndim == 1
        self._two_lam = 2.0 * lam if integral else lam
        self._lam2 = lam * lam if integral else np.zeros(self.n)
        self._inv_phi = 1.0 / phi
        self._diff = None if measurement_rate else _FilteredDerivative(self.n, dt, Tf,
                                                                       "backward-euler")
        n = self.n
        self._z = np.zeros(n)          # int(e) dt
        self._s = np.zeros(n)
        self._e = np.zeros(n)
        self._ed = np.zeros(n)
        self._ar = np.zeros(n)
        self._v = np.zeros(n)
        self._u = np.zeros(n)
        self._uc = np.zeros(n)
        self._dz = np.zeros(n)
        self._tmp = np.zeros(n)

    def kernel_parameters(self) -> np.ndarray:
        """The law as `smc_kernel_step`'s parameters (`smc_kernel_sizes`).

        Raises
        ------
        NotImplementedError
            A controller the compiled law does not cover: a model callable instead of M, D, or
            a rate estimated from y (``measurement_rate=False``).
        """
        if self.model is not None:
            raise NotImplementedError("SlidingModeController.kernel_parameters: the compiled law "
                                      "takes the linear model M, D, not a model callable")
        if not self.measurement_rate:
            raise NotImplementedError("SlidingModeController.kernel_parameters: the compiled law "
                                      "takes the measured rate (measurement_rate=True)")
        n = self.n
        par = np.zeros(smc_kernel_sizes(n)[1])
        par[0:_SMC_HEADER] = n, self.dt, 1.0 if self.integral else 0.0, 1.0 if self._diag else 0.0
        o = _SMC_HEADER
        for block in (self._two_lam, self._lam2, self._inv_phi, self.K, self.Kd, self.umax):
            par[o:o + n] = block
            o += n
        M = np.diag(self.M) if self._diag else self.M
        D = np.diag(self.D) if self._diag else self.D
        par[o:o + n * n] = np.asarray(M, float).ravel()
        par[o + n * n:o + 2 * n * n] = np.asarray(D, float).ravel()
        return par

    def kernel_memory(self) -> np.ndarray:
        """`smc_kernel_step`'s memory in the reset state: the integral of e, zero."""
        return np.zeros(smc_kernel_sizes(self.n)[0])

    @property
    def sigma(self) -> np.ndarray:
        v = self._s.view()
        v.flags.writeable = False
        return v

    def reset(self) -> None:
        """Zero the integral of e, the rate estimate and the stored sigma."""
        self._z.fill(0.0)
        self._s.fill(0.0)
        if self._diff is not None:
            self._diff.reset()

    def step(self, t: float, y, r, ydot=None, rdot=None, rddot=None) -> np.ndarray:
        """One sample: measured output ``y``, reference ``r`` -> command ``u`` (all (n,)).

        ``ydot`` is the measured rate (required with ``measurement_rate=True``, refused
        otherwise); ``rdot`` and ``rddot`` the reference rate and acceleration (default 0).
        """
        own = "SlidingModeController"
        n = self.n
        y = as_vector(own, "y", y, n)
        r = as_vector(own, "r", r, n)
        v = self._v
        if self.measurement_rate:
            if ydot is None:
                raise InputError(f"{own}.step: designed with measurement_rate=True; pass ydot")
            np.copyto(v, as_vector(own, "ydot", ydot, n))
        else:
            if ydot is not None:
                raise InputError(f"{own}.step: ydot given but the controller differentiates y; "
                                 "design with measurement_rate=True to use a measured rate")
            np.copyto(v, self._diff.update(y))
        e, ed, s, ar, tmp = self._e, self._ed, self._s, self._ar, self._tmp
        np.subtract(y, r, out=e)
        np.copyto(ed, v)
        if rdot is not None:
            ed -= as_vector(own, "rdot", rdot, n)
        # s = ed + (2) lam e (+ lam^2 z)
        np.multiply(self._two_lam, e, out=s)
        s += ed
        np.multiply(self._lam2, self._z, out=tmp)
        s += tmp
        # a_r = rddot - (2) lam ed (- lam^2 e)
        np.multiply(self._two_lam, ed, out=ar)
        np.negative(ar, out=ar)
        np.multiply(self._lam2, e, out=tmp)
        ar -= tmp
        if rddot is not None:
            ar += as_vector(own, "rddot", rddot, n)
        uc = self._uc
        if self.model is not None:
            ueq = np.asarray(self.model(t, y, v, ar), dtype=float)
            if ueq.shape != (n,):
                raise InputError(f"{own}.step: model(t, y, ydot, a_r) returned shape "
                                 f"{ueq.shape}; expected ({n},)")
            np.copyto(uc, ueq)
        elif self._diag:
            np.multiply(self.M, ar, out=uc)
            np.multiply(self.D, v, out=tmp)
            uc += tmp
        else:
            np.matmul(self.M, ar, out=uc)
            uc += self.D @ v
        np.multiply(self.Kd, s, out=tmp)
        uc -= tmp
        # switching term on the boundary layer: sat(s / phi)
        np.multiply(s, self._inv_phi, out=tmp)
        np.clip(tmp, -1.0, 1.0, out=tmp)
        tmp *= self.K
        uc -= tmp
        u = self._u
        np.clip(uc, -self.umax, self.umax, out=u)
        if self.integral:
            # z grows with e and lowers u; freeze it where that would push u further into
            # saturation: (uc - u) e < 0
            np.subtract(uc, u, out=tmp)
            tmp *= e
            dz = self._dz
            np.multiply(self.dt, e, out=dz)
            dz[tmp < 0.0] = 0.0
            self._z += dz
        return u.copy()

    def __repr__(self) -> str:
        return (f"SlidingModeController(n={self.n}, lam={self.lam}, K={self.K}, phi={self.phi}, "
                f"integral={self.integral})")


def _model_matrix(own: str, name: str, value, n: int, *, positive: bool):
    a = np.asarray(value, dtype=float)
    if a.ndim <= 1:
        a = per_channel(own, name, value, n, lower=0.0 if positive else None, strict=positive)
        return a
    if a.shape != (n, n):
        raise InputError(f"{own}: {name} must be a scalar, ({n},) or ({n}, {n}); got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{own}: {name} must be finite")
    if positive:
        ev = np.linalg.eigvalsh(0.5 * (a + a.T))
        if ev.min() <= 0.0:
            raise InputError(f"{own}: {name} must be positive definite (smallest eigenvalue of "
                             f"its symmetric part {ev.min():.3g})")
    return a.copy()


def smc_rule(plant, dt) -> dict:
    """Default SMC of a vehicle plant (`rovlab.control.tuning`): integral surface with
    ``lam = w_p`` (the position bandwidth), equivalent control from the channels' mass and linear
    damping, ``umax`` the force the thrusters deliver (as a demand), switching gain ``K = umax / 2``
    and the boundary layer ``phi = K / (m w_v)``, so that inside the layer s decays at the velocity
    bandwidth (the layer's linear gain K / phi is m w_v)."""
    from rovlab.control.tuning import bandwidths, demand_limits

    bw = bandwidths(plant, dt)
    lo, hi = demand_limits(plant)
    umax = np.minimum(-lo, hi)
    K = 0.5 * umax
    return {"lam": bw.position, "K": K, "phi": K / (plant.data.mass * bw.velocity), "umax": umax,
            "M": plant.data.mass, "D": plant.data.damping, "integral": True}


@dataclass
class SlidingModeDesign(Design):
    """Design object for the boundary-layer SMC (see module docstring for the law).

    Per-channel parameters are scalars or (n,) arrays.  Nothing is computed until
    :meth:`design`, which fills ``n_``, ``eta_`` (reaching rate (K - D_bar)/M per channel, when
    ``disturbance_bound`` and a diagonal ``M`` are given) and ``layer_gain_`` (dt (Kd + K/phi)/M,
    the sampled boundary-layer loop gain; < 2 for a non-chattering layer).

    Parameters
    ----------
    lam : float or (n,)
        Surface slope lambda (1/s), > 0; the closed-loop bandwidth on the surface.
    K : float or (n,)
        Switching gain (force units), > 0; must exceed the disturbance and model-error bound.
    phi : float or (n,)
        Boundary-layer thickness (units of s), > 0.
    dt : float
        Sample time (s), > 0, required.
    M, D : float, (n,) or (n, n), optional
        Linear model ``M xddot + D xdot = u`` for the equivalent control (M positive definite,
        D defaults to 0).  Exclusive with ``model``.
    model : callable, optional
        ``model(t, y, ydot, a_r) -> u_eq`` (n,): the model-based equivalent control
        ``M_hat(y) a_r + n_hat(y, ydot)`` for a general (nonlinear, coupled) model.
    Kd : float or (n,)
        Linear gain on s (Fossen's K_d), >= 0.
    umax : float or (n,), optional
        Symmetric actuator limit |u| <= umax (None: unbounded).
    integral : bool
        Use the integral surface ``s = edot + 2 lam e + lam^2 int e`` (no steady-state error
        under a constant disturbance).
    Tf : float or (n,), optional
        Filter time constant of the rate estimate when ``measurement_rate`` is False (default 0:
        plain backward difference).
    measurement_rate : bool
        ``step`` takes the measured rate ``ydot``.
    disturbance_bound : float or (n,), optional
        Known bound D_bar on |d| (plus model error).  If given, K <= D_bar raises DesignError.
    """

    lam: object = None
    K: object = None
    phi: object = None
    dt: float | None = None
    M: object = None
    D: object = None
    model: object = None
    Kd: object = 0.0
    umax: object = None
    integral: bool | None = None
    Tf: object = None
    measurement_rate: bool = False
    disturbance_bound: object = None
    reference_model: object = None

    n_: int | None = field(default=None, init=False, repr=False)
    eta_: np.ndarray | None = field(default=None, init=False, repr=False)
    layer_gain_: np.ndarray | None = field(default=None, init=False, repr=False)
    params_: dict | None = field(default=None, init=False, repr=False)
    law_: object = field(default=None, init=False, repr=False)
    controller_: object = field(default=None, init=False, repr=False)

    def design(self, plant=None) -> "SlidingModeDesign":
        """Validate and build the controller (``controller_``); returns self.

        Parameters
        ----------
        plant : None, int, a system with ``noutputs`` or a vehicle plant
            A vehicle plant supplies every parameter left at None (`smc_rule`: the model M, D,
            the gains, the integral surface) and the channels, and ``controller_`` then runs on
            the body-frame errors of those channels; otherwise the plant fixes the number of
            channels only and the model is given by ``M``/``D`` or ``model``.

        Raises
        ------
        InputError
            Missing or non-positive lam, K, phi, dt; M not positive; both or neither of
            ``model`` and ``M``; shapes that disagree.
        DesignError
            ``K <= disturbance_bound`` on some channel: the sliding condition cannot hold.
        """
        own = "SlidingModeDesign"
        dt = check_dt(own, self.dt)
        vehicle = is_vehicle_plant(plant)
        given = {"lam": self.lam, "K": self.K, "phi": self.phi, "umax": self.umax,
                 "integral": self.integral}
        if self.model is None:
            given.update(M=self.M, D=self.D)
        g = fill_from_rule(given, plant, lambda: smc_rule(plant, dt))
        g.setdefault("M", self.M)
        g.setdefault("D", self.D)
        for name in ("lam", "K", "phi"):
            if g[name] is None:
                raise InputError(f"{own}: {name} is required")
        if self.model is not None and (self.M is not None or self.D is not None):
            raise InputError(f"{own}: give either model or the linear model M, D, not both")
        if self.model is None and g["M"] is None:
            raise InputError(f"{own}: the equivalent control needs a model: give M (and D) or "
                             "model(t, y, ydot, a_r)")
        if self.model is not None and not callable(self.model):
            raise InputError(f"{own}: model must be callable model(t, y, ydot, a_r) -> u_eq")
        n = channel_count(own, plant.n if vehicle else plant,
                          {"lam": g["lam"], "K": g["K"], "phi": g["phi"], "M": g["M"], "D": g["D"],
                           "Kd": self.Kd, "umax": g["umax"], "Tf": self.Tf,
                           "disturbance_bound": self.disturbance_bound})
        lam = per_channel(own, "lam", g["lam"], n, lower=0.0, strict=True)
        K = per_channel(own, "K", g["K"], n, lower=0.0, strict=True)
        phi = per_channel(own, "phi", g["phi"], n, lower=0.0, strict=True)
        Kd = per_channel(own, "Kd", self.Kd, n, lower=0.0)
        umax = per_channel(own, "umax", np.inf if g["umax"] is None else g["umax"], n,
                            lower=0.0, strict=True, allow_inf=True)
        Tf = per_channel(own, "Tf", 0.0 if self.Tf is None else self.Tf, n, lower=0.0)
        M = D = None
        if g["M"] is not None:
            M = _model_matrix(own, "M", g["M"], n, positive=True)
            D = _model_matrix(own, "D", 0.0 if g["D"] is None else g["D"], n, positive=False)
            if M.ndim != D.ndim:
                # one representation in the loop: promote the diagonal one
                M = np.diag(M) if M.ndim == 1 else M
                D = np.diag(D) if D.ndim == 1 else D
        eta = None
        m_eff = None
        if M is not None:
            m_eff = M if M.ndim == 1 else np.full(n, np.linalg.eigvalsh(0.5 * (M + M.T)).min())
        if self.disturbance_bound is not None:
            Dbar = per_channel(own, "disturbance_bound", self.disturbance_bound, n, lower=0.0)
            if np.any(K <= Dbar):
                raise DesignError(f"{own}: switching gain K = {K} does not exceed the disturbance "
                                  f"bound {Dbar} on every channel; the sliding condition "
                                  "s s_dot <= -eta |s| cannot hold: raise K")
            if M is not None and M.ndim == 1:
                eta = (K - Dbar) / M
        layer_gain = None
        if m_eff is not None:
            layer_gain = dt * (Kd + K / phi) / m_eff
            if np.any(layer_gain >= 2.0):
                _log.warning("SlidingModeDesign: dt (Kd + K/phi)/M = %s >= 2: the boundary layer "
                             "is thinner than the sampling resolves and the command will chatter; "
                             "raise phi or lower dt", np.array2string(layer_gain, precision=3))
        self.n_, self.eta_, self.layer_gain_ = n, eta, layer_gain
        integral = bool(g["integral"]) if g["integral"] is not None else False
        self.params_ = {"lam": lam, "K": K, "phi": phi, "umax": umax, "Kd": Kd, "M": M, "D": D,
                        "integral": integral}
        self.law_ = SlidingModeController(lam=lam, K=K, phi=phi, Kd=Kd, umax=umax, M=M, D=D,
                                          model=self.model, dt=dt, integral=integral, Tf=Tf,
                                          measurement_rate=True if vehicle else bool(self.measurement_rate))
        self.controller_ = (on_vehicle(self.law_, plant, "smc", reference_model=self.reference_model, dt=dt)
                            if vehicle else self.law_)
        return self
