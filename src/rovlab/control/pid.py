"""Discrete PID per channel with a filtered derivative, set-point weighting and anti-windup.

The continuous law is the two-degree-of-freedom PID of Astrom & Hagglund (1995, ch. 3; 2006,
ch. 3), in parallel form and per channel:

    v = Kp (b r - y) + Ki int(r - y) dt + Kd s / (Tf s + 1) (c r - y),     u = sat(v, umin, umax)

with set-point weight ``b`` on the proportional term and ``c`` = 1 (``derivative_on="error"``) or
``c`` = 0 (``derivative_on="measurement"``, no derivative kick on a set-point step).  The filter
time constant is either given directly (``Tf``) or in the N-form of Astrom & Hagglund,
``Tf = Td / N = Kd / (N Kp)``, which caps the high-frequency gain of the derivative term at
``Kd / Tf = N Kp``; N = 2..20 is the usual range.

Discretisation (sample time ``dt`` = h), following the computer implementation of
Astrom & Hagglund (1995, ch. 3) and Astrom & Wittenmark, *Computer-Controlled Systems*:

* proportional: exact, ``P_k = Kp (b r_k - y_k)``;
* derivative: the filter ``Kd s / (Tf s + 1)`` discretised by backward Euler (default)

      D_k = Tf / (Tf + h) D_{k-1} + Kd / (Tf + h) (x_k - x_{k-1}),    x = c r - y,

  which is stable for every Tf > 0 and tends to the plain backward difference as Tf -> 0; or by
  Tustin (``discretization="tustin"``), ``D_k = (2Tf - h)/(2Tf + h) D_{k-1} + 2Kd/(2Tf + h)
  (x_k - x_{k-1})``, which rings (negative real pole) unless Tf >= h/2, so smaller Tf is refused.
  Either way a step of size Delta in the measurement moves D by at most ``Kd Delta / Tf``.
  ``x_{-1}`` is taken equal to ``x_0`` so the first sample gives no start-up kick;
* integral: forward Euler, updated after the output is computed (the command then depends on the
  current sample only through P and D, as in Astrom & Hagglund's listing):

      I_{k+1} = I_k + Ki h e_k + (h / Tt) (u_k - v_k)          (back-calculation)

Anti-windup (Astrom & Hagglund 1995, ch. 3, integrator windup):

* ``"back-calculation"``: the saturation excess ``u - v`` is fed back to the integrator with the
  tracking time constant Tt.  Default ``Tt = sqrt(Ti Td)`` (their rule of thumb, Ti = Kp/Ki,
  Td = Kd/Kp); for a PI (Td = 0) the rule gives 0 and ``Tt = Ti`` is used instead.  Tt < h would
  make the discrete tracking loop overcorrect (|1 - h/Tt| > 1 for Tt < h/2), so the default is
  raised to h and a smaller explicit Tt is refused;
* ``"clamping"`` (conditional integration): the integrator is frozen while the output is saturated
  and the error would drive it further into saturation;
* ``None``: no protection (for comparison: the integrator winds up).

With ``measurement_rate=True`` the caller passes the measured rate ``ydot`` (for a position loop,
e.g. the velocity) and the derivative term becomes ``Kd (c rdot_f - ydot)``: the measured rate is
used unfiltered (it is measured, not differentiated), ``rdot_f`` is the filtered difference of r
when ``derivative_on="error"``.

References
----------
K. J. Astrom and T. Hagglund, *PID Controllers: Theory, Design, and Tuning*, 2nd ed., ISA, 1995,
ch. 3 (derivative filter, set-point weighting, integrator windup, digital implementation).
K. J. Astrom and T. Hagglund, *Advanced PID Control*, ISA, 2006, ch. 3.
T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., Wiley, 2021,
ch. 12 (PID-type motion control of marine craft, of which this is the per-channel building block).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from rovlab.control._compiled import np_clip
from rovlab._validate import as_vector, channel_count, check_choice, check_dt, limits, per_channel
from rovlab.control.base import Design
from rovlab.control.tuning import fill_from_rule, is_vehicle_plant
from rovlab.control.vehicle_channels import on_vehicle
from rovlab.errors import InputError

__all__ = ["PIDDesign", "PIDController", "pid_rule"]

_ANTI_WINDUP = ("back-calculation", "clamping", None)
_DERIVATIVE_ON = ("measurement", "error")
_DISCRETIZATION = ("backward-euler", "tustin")


# ---------------------------------------------------------------------------------------------
# shared helpers (also used by sliding_mode, fuzzy and cascade)
# ---------------------------------------------------------------------------------------------













class _FilteredDerivative:
    """Filtered derivative ``s / (Tf s + 1)`` of a vector signal, discretised per channel.

    Backward Euler: ``d_k = a d_{k-1} + g (x_k - x_{k-1})`` with ``a = Tf/(Tf+h)``,
    ``g = 1/(Tf+h)``; Tustin: ``a = (2Tf-h)/(2Tf+h)``, ``g = 2/(2Tf+h)``.  ``Tf = 0`` with backward
    Euler is the plain backward difference.  The first sample after ``reset`` returns zero (the
    past is taken equal to the first sample) so a controller starting away from its set point gets
    no start-up kick.
    """

    __slots__ = ("a", "g", "_prev", "_d", "_tmp", "_started")

    def __init__(self, n: int, dt: float, Tf, method: str):
        Tf = np.broadcast_to(np.asarray(Tf, float), (n,))
        if method == "tustin":
            self.a = (2.0 * Tf - dt) / (2.0 * Tf + dt)
            self.g = 2.0 / (2.0 * Tf + dt)
        else:
            self.a = Tf / (Tf + dt)
            self.g = 1.0 / (Tf + dt)
        self._prev = np.zeros(n)
        self._d = np.zeros(n)
        self._tmp = np.zeros(n)
        self._started = False

    def reset(self) -> None:
        self._prev.fill(0.0)
        self._d.fill(0.0)
        self._started = False

    def update(self, x: np.ndarray) -> np.ndarray:
        """Advance one sample with input ``x``; returns the internal derivative buffer."""
        if not self._started:
            self._prev[:] = x
            self._started = True
        np.subtract(x, self._prev, out=self._tmp)
        self._tmp *= self.g
        self._d *= self.a
        self._d += self._tmp
        self._prev[:] = x
        return self._d


# ---------------------------------------------------------------------------------------------
# PID
# ---------------------------------------------------------------------------------------------

#: anti-windup modes of the compiled law
_AW_CODE = {None: 0.0, "back-calculation": 1.0, "clamping": 2.0}


def pid_kernel_sizes(n: int) -> tuple[int, int]:
    """(memory, parameters) of `pid_kernel_step` for n channels."""
    return 3 * n + 1, 4 + 10 * n


@njit(cache=True)
def pid_kernel_step(t, y, r, ydot, mem, cpar, out):
    """Compiled `PIDController.step` (a measured rate, or no derivative term); the same
    operations in the same order.

    cpar = [n, anti-windup (0 none, 1 back-calculation, 2 clamping), has D, c any | Kp | b | c |
    Kd | Ki dt | dt / Tt | umin | umax | filter a | filter g (n each)]; mem = [I | filter past |
    filter output (n each) | started].
    """
    n = int(cpar[0])
    aw, has_d, c_any = cpar[1], cpar[2] > 0.5, cpar[3] > 0.5
    Kp, b, c, Kd = cpar[4:4 + n], cpar[4 + n:4 + 2 * n], cpar[4 + 2 * n:4 + 3 * n], cpar[4 + 3 * n:4 + 4 * n]
    kidt, awg = cpar[4 + 4 * n:4 + 5 * n], cpar[4 + 5 * n:4 + 6 * n]
    umin, umax = cpar[4 + 6 * n:4 + 7 * n], cpar[4 + 7 * n:4 + 8 * n]
    fa, fg = cpar[4 + 8 * n:4 + 9 * n], cpar[4 + 9 * n:4 + 10 * n]
    I, prev, d = mem[0:n], mem[n:2 * n], mem[2 * n:3 * n]
    if has_d and c_any and mem[3 * n] == 0.0:
        for i in range(n):
            prev[i] = c[i] * r[i]
        mem[3 * n] = 1.0
    for i in range(n):
        e = r[i] - y[i]
        v = (b[i] * r[i] - y[i]) * Kp[i] + I[i]
        if has_d:
            if c_any:
                x = c[i] * r[i]
                d[i] = d[i] * fa[i] + (x - prev[i]) * fg[i]
                prev[i] = x
                tmp = d[i] - ydot[i]
            else:
                tmp = -ydot[i]
            v += tmp * Kd[i]
        u = np_clip(v, umin[i], umax[i])
        out[i] = u
        inc = kidt[i] * e
        if aw == 1.0:
            inc += (u - v) * awg[i]
        elif aw == 2.0:
            if (v - u) * e > 0.0:
                inc = 0.0
        I[i] += inc

class PIDController:
    """Per-channel discrete PID produced by :meth:`PIDDesign.design` (see module docstring).

    Attributes
    ----------
    Kp, Ki, Kd, b, c, Tf, Tt, umin, umax : (n,) arrays
        The designed per-channel parameters (``c`` = 1 for derivative on error, 0 on measurement).
    dt : float
        Sample time.
    integral : (n,) array
        The integrator state (read-only view; ``reset()`` zeroes it).
    """

    output_kind = "tau_c"  # the per-channel command; the integration maps channels to DOFs

    def __init__(self, *, Kp, Ki, Kd, b, c, Tf, Tt, umin, umax, dt, anti_windup,
                 discretization, measurement_rate, name="pid"):
        self.n = Kp.size
        self.Kp, self.Ki, self.Kd, self.b, self.c = Kp, Ki, Kd, b, c
        self.Tf, self.Tt, self.umin, self.umax = Tf, Tt, umin, umax
        self.dt = dt
        self.anti_windup = anti_windup
        self.discretization = discretization
        self.measurement_rate = measurement_rate
        self.name = name
        self._has_d = bool(np.any(Kd != 0.0))
        self._ki_dt = Ki * dt
        # h/Tt; Tt = inf (no integral, or no back-calculation) gives 0
        self._aw = dt / Tt
        self._c_any = bool(np.any(c != 0.0))
        # with a measured rate only the reference needs differencing (and only if c != 0)
        # channels without a derivative get a harmless unit filter (their D is multiplied by 0)
        self._diff = _FilteredDerivative(self.n, dt, np.where(np.isfinite(Tf), Tf, 1.0),
                                         discretization)
        n = self.n
        self._I = np.zeros(n)
        self._e = np.zeros(n)
        self._v = np.zeros(n)
        self._u = np.zeros(n)
        self._x = np.zeros(n)
        self._tmp = np.zeros(n)

    @property
    def integral(self) -> np.ndarray:
        v = self._I.view()
        v.flags.writeable = False
        return v

    def reset(self) -> None:
        """Zero the integrator and the derivative filter (the state right after design)."""
        self._I.fill(0.0)
        self._diff.reset()

    def step(self, t: float, y, r, ydot=None) -> np.ndarray:
        """One sample: measurement ``y`` (n), reference ``r`` (n) -> command ``u`` (n).

        ``ydot`` (n) is the measured rate of ``y``; required when the controller was designed
        with ``measurement_rate=True`` and refused otherwise.
        """
        y = as_vector("PIDController", "y", y, self.n)
        r = as_vector("PIDController", "r", r, self.n)
        e, v, x, tmp = self._e, self._v, self._x, self._tmp
        np.subtract(r, y, out=e)
        # P with set-point weight b
        np.multiply(self.b, r, out=v)
        v -= y
        v *= self.Kp
        v += self._I
        if self.measurement_rate:
            if ydot is None:
                raise InputError("PIDController.step: this controller was designed with "
                                 "measurement_rate=True; pass ydot")
        elif ydot is not None:
            raise InputError("PIDController.step: ydot given but the controller differentiates "
                             "the measurement; design with measurement_rate=True to use a "
                             "measured rate")
        if self._has_d:
            if self.measurement_rate:
                ydot = as_vector("PIDController", "ydot", ydot, self.n)
                if self._c_any:
                    np.multiply(self.c, r, out=x)
                    rate = self._diff.update(x)
                    np.subtract(rate, ydot, out=tmp)
                else:
                    np.negative(ydot, out=tmp)
            else:
                np.multiply(self.c, r, out=x)
                x -= y
                np.copyto(tmp, self._diff.update(x))
            tmp *= self.Kd
            v += tmp
        u = self._u
        np.clip(v, self.umin, self.umax, out=u)
        # integrator update (forward Euler, after the output: see module docstring)
        np.multiply(self._ki_dt, e, out=tmp)
        if self.anti_windup == "back-calculation":
            np.subtract(u, v, out=x)
            x *= self._aw
            tmp += x
        elif self.anti_windup == "clamping":
            # freeze where saturated and the error pushes further out: (v - u) e > 0
            np.subtract(v, u, out=x)
            x *= e
            tmp[x > 0.0] = 0.0
        self._I += tmp
        return u.copy()

    def kernel_parameters(self) -> np.ndarray:
        """The law as `pid_kernel_step`'s parameters.

        Raises
        ------
        NotImplementedError
            A derivative term on a differentiated measurement (``measurement_rate=False`` with
            Kd > 0): the compiled law takes the measured rate.
        """
        if self._has_d and not self.measurement_rate:
            raise NotImplementedError("PIDController: the compiled law needs the measured rate for its D term")
        n = self.n
        head = [float(n), _AW_CODE[self.anti_windup], float(self._has_d), float(self._c_any)]
        return np.concatenate([head, self.Kp, self.b, self.c, self.Kd, self._ki_dt, self._aw, self.umin,
                               self.umax, self._diff.a, self._diff.g]).astype(float)

    def kernel_memory(self) -> np.ndarray:
        """`pid_kernel_step`'s memory at reset."""
        return np.zeros(pid_kernel_sizes(self.n)[0])

    def __repr__(self) -> str:
        return (f"PIDController(n={self.n}, Kp={self.Kp}, Ki={self.Ki}, Kd={self.Kd}, "
                f"dt={self.dt}, anti_windup={self.anti_windup!r})")


def pid_rule(plant, dt) -> dict:
    """Default PID of a vehicle plant (`rovlab.control.tuning`): per channel the closed loop of
    ``m s^2 + d s + k`` with a triple pole at the position bandwidth w_p
    (`tuning.pid_pole_placement`), saturating at the force the thrusters deliver."""
    from rovlab.control.tuning import bandwidths, demand_limits, pid_pole_placement

    d = plant.data
    Kp, Ki, Kd = pid_pole_placement(d.mass, d.damping, d.stiffness, bandwidths(plant, dt).position)
    umin, umax = demand_limits(plant)
    return {"Kp": Kp, "Ki": Ki, "Kd": Kd, "umin": umin, "umax": umax}


@dataclass
class PIDDesign(Design):
    """Design object for the per-channel discrete PID (see module docstring for the law).

    Every gain may be a scalar (all channels) or one value per channel.  Nothing is computed
    until :meth:`design`, which fills ``n_``, ``Tf_``, ``Tt_``, ``Ti_``, ``Td_``, ``params_``,
    ``law_`` (the :class:`PIDController`) and ``controller_`` and returns the design.  Designed on
    a vehicle plant (`rovlab.linear.plants.Plant`), the gains and limits left at None follow
    `pid_rule` and ``controller_`` runs the law on the body-frame errors of the plant's channels
    (`rovlab.control.vehicle_channels.BodyFrameChannels`); on anything else ``controller_`` is the
    channel law itself and Ki, Kd default to 0.

    Parameters
    ----------
    Kp, Ki, Kd : float or (n,)
        Proportional, integral (1/s) and derivative (s) gains of the parallel form, >= 0
        (``Kp`` is required without a vehicle plant).
    dt : float
        Sample time h (s), > 0, required.
    Tf : float or (n,), optional
        Derivative filter time constant (s), > 0.  Alternatively give ``N`` (then
        ``Tf = Kd / (N Kp)``); with neither, ``N = 10``.  Unused where Kd = 0.
    N : float, optional
        Derivative gain limit of the N-form (Astrom & Hagglund), > 0; exclusive with ``Tf``.
    umin, umax : float or (n,), optional
        Actuator saturation (None: unbounded).
    anti_windup : {"back-calculation", "clamping", None}
        Integrator windup protection.
    Tt : float or (n,), optional
        Tracking time constant of back-calculation (s), >= dt.  Default sqrt(Ti Td), or Ti for a PI.
    derivative_on : {"measurement", "error"}
        Differentiate -y only (no set-point kick) or the error r - y.
    b : float or (n,)
        Set-point weight of the proportional term, >= 0 (1: error feedback).
    discretization : {"backward-euler", "tustin"}
        Discretisation of the derivative filter.
    measurement_rate : bool
        If True, ``step`` takes the measured rate ``ydot`` instead of differentiating ``y``.
    reference_model : None, bool or ReferenceModel
        On a vehicle plant the set point is tracked through the reference model of the rule
        (`rovlab.control.reference_model`; None or True); False tracks the raw set point.
    """

    Kp: object = None
    Ki: object = None
    Kd: object = None
    dt: float | None = None
    Tf: object = None
    N: object = None
    umin: object = None
    umax: object = None
    anti_windup: str | None = "back-calculation"
    Tt: object = None
    derivative_on: str = "measurement"
    b: object = 1.0
    discretization: str = "backward-euler"
    measurement_rate: bool = False
    reference_model: object = None

    n_: int | None = field(default=None, init=False, repr=False)
    Tf_: np.ndarray | None = field(default=None, init=False, repr=False)
    Tt_: np.ndarray | None = field(default=None, init=False, repr=False)
    Ti_: np.ndarray | None = field(default=None, init=False, repr=False)
    Td_: np.ndarray | None = field(default=None, init=False, repr=False)
    params_: dict | None = field(default=None, init=False, repr=False)
    law_: object = field(default=None, init=False, repr=False)
    controller_: object = field(default=None, init=False, repr=False)

    def design(self, plant=None) -> "PIDDesign":
        """Validate the parameters and build the controller (``controller_``); returns self.

        Parameters
        ----------
        plant : None, int, a system with ``noutputs``, or a vehicle plant
            A vehicle plant supplies the defaults (`pid_rule`) and the channels; otherwise it
            only fixes the number of channels (the PID itself is not model-based), or the length
            of the per-channel parameters decides, 1 if all are scalars.

        Raises
        ------
        InputError
            A negative gain, a non-positive dt/Tf/N, Tt < dt, umin >= umax, an unknown option.
        """
        own = "PIDDesign"
        check_choice(own, "anti_windup", self.anti_windup, _ANTI_WINDUP)
        check_choice(own, "derivative_on", self.derivative_on, _DERIVATIVE_ON)
        check_choice(own, "discretization", self.discretization, _DISCRETIZATION)
        dt = check_dt(own, self.dt)
        vehicle = is_vehicle_plant(plant)
        g = fill_from_rule({"Kp": self.Kp, "Ki": self.Ki, "Kd": self.Kd, "umin": self.umin,
                            "umax": self.umax}, plant, lambda: pid_rule(plant, dt))
        if g["Kp"] is None:
            raise InputError(f"{own}: Kp is required (0 for a pure I or D channel), or design on a vehicle plant "
                             "(rovlab.linear.plants.velocity_plant), from which the rule derives it")
        g["Ki"] = 0.0 if g["Ki"] is None else g["Ki"]
        g["Kd"] = 0.0 if g["Kd"] is None else g["Kd"]
        measurement_rate = True if vehicle else bool(self.measurement_rate)
        n = channel_count(own, plant.n if vehicle else plant,
                          {"Kp": g["Kp"], "Ki": g["Ki"], "Kd": g["Kd"], "Tf": self.Tf, "Tt": self.Tt,
                           "umin": g["umin"], "umax": g["umax"], "b": self.b, "N": self.N})
        Kp = per_channel(own, "Kp", g["Kp"], n, lower=0.0)
        Ki = per_channel(own, "Ki", g["Ki"], n, lower=0.0)
        Kd = per_channel(own, "Kd", g["Kd"], n, lower=0.0)
        b = per_channel(own, "b", self.b, n, lower=0.0)
        umin, umax = limits(own, g["umin"], g["umax"], n)
        c = np.full(n, 1.0 if self.derivative_on == "error" else 0.0)

        with np.errstate(divide="ignore", invalid="ignore"):
            Ti = np.where(Ki > 0, Kp / Ki, np.inf)
            Td = np.where(Kp > 0, Kd / Kp, np.nan)

        if self.Tf is not None and self.N is not None:
            raise InputError(f"{own}: give either Tf or N (Tf = Kd/(N Kp)), not both")
        needs_filter = (Kd > 0) & ~(measurement_rate & (c == 0))
        if self.Tf is not None:
            Tf = per_channel(own, "Tf", self.Tf, n, lower=0.0, strict=True)
        else:
            Nf = per_channel(own, "N", 10.0 if self.N is None else self.N, n, lower=0.0,
                              strict=True)
            if np.any(needs_filter & (Kp == 0)):
                raise InputError(f"{own}: the N-form Tf = Kd/(N Kp) needs Kp > 0; give Tf "
                                 "explicitly for a channel with Kp = 0 and Kd > 0")
            with np.errstate(divide="ignore", invalid="ignore"):
                Tf = np.where(needs_filter, Kd / (Nf * Kp), np.inf)
        if self.discretization == "tustin" and np.any(needs_filter & (Tf < dt / 2)):
            raise InputError(f"{own}: Tf = {Tf} is below dt/2 = {dt / 2:g}: Tustin maps the filter "
                             "pole to a negative real z (ringing); use a larger Tf or "
                             "discretization='backward-euler'")

        if self.anti_windup == "back-calculation":
            if self.Tt is not None:
                Tt = per_channel(own, "Tt", self.Tt, n, lower=0.0, strict=True, allow_inf=True)
                if np.any((Ki > 0) & (Tt < dt)):
                    raise InputError(f"{own}: Tt = {Tt} is below dt = {dt:g}; the discrete "
                                     "back-calculation would overcorrect the integrator")
            else:
                if np.any((Ki > 0) & (Kp == 0)):
                    raise InputError(f"{own}: back-calculation on a pure integral channel "
                                     "(Kp = 0) needs an explicit Tt")
                with np.errstate(invalid="ignore"):
                    Tt = np.where(np.nan_to_num(Td) > 0, np.sqrt(Ti * np.nan_to_num(Td)), Ti)
                Tt = np.where(Ki > 0, np.maximum(Tt, dt), np.inf)
        else:
            Tt = np.full(n, np.inf)

        self.n_, self.Tf_, self.Tt_, self.Ti_, self.Td_ = n, Tf, Tt, Ti, Td
        self.params_ = {"Kp": Kp, "Ki": Ki, "Kd": Kd, "umin": umin, "umax": umax, "Tf": Tf, "Tt": Tt}
        self.law_ = PIDController(Kp=Kp, Ki=Ki, Kd=Kd, b=b, c=c, Tf=Tf, Tt=Tt, umin=umin, umax=umax,
                                  dt=dt, anti_windup=self.anti_windup,
                                  discretization=self.discretization, measurement_rate=measurement_rate)
        self.controller_ = (on_vehicle(self.law_, plant, "pid", reference_model=self.reference_model, dt=dt)
                            if vehicle else self.law_)
        return self
