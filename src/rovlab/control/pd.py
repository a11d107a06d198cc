"""Nonlinear PD station keeping with optional integral action (Fossen 2021 eq 12.54-12.56).

    tau_c = J(eta)^T (K_p e + K_i int(e) dt) + K_d (nu_ref - nu),    e = eta_ref - eta

with the heading error wrapped to (-pi, pi].  The pose error is taken in NED and carried to BODY
by J^T, so the law does not depend on the heading the vehicle happens to have.  With K_i = 0 it
is Fossen's PD (eq 12.54, no gravity compensation), the single-loop "PD only" of paper 001
Table 2; with K_i > 0 it is his nonlinear PID (eq 12.56), which holds station without offset under
a constant current, a tether pull or a net buoyancy.

Integrator windup (documented choice): DOF i integrates only while its error is inside the zone
``|e_i| < zone_i`` (default the error at which the proportional term alone asks for the whole
force, F_i / K_p,i), and the integral term is clamped to ``|K_i,i int e_i| <= I_max,i`` (default
F_i): a large step is handled by the PD part and the integral only trims the last centimetres.

Default gains on a vehicle plant (`pd_rule`): per controlled DOF the pole placement of
`rovlab.control.tuning.pid_pole_placement` at the position bandwidth w_p (triple pole with
integral action, double pole without); the uncontrolled DOFs get zero gains.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from rovlab._validate import check_dt, per_channel
from rovlab.control.base import Design
from rovlab.control.tuning import (bandwidths, fill_from_rule, is_vehicle_plant, pid_pole_placement,
                                   require_plant)
from rovlab.control.vehicle_channels import with_reference
from rovlab.errors import InputError
from rovlab.kinematics import rzyx, tzyx

#: size of the parameter vector of the compiled law: Kp, Kd, Ki, zone, I_max (6 each), dt, frame
N_PARAMS = 32


@njit(cache=True, inline="always")
def pd_kernel_step(t, y, ref, mem, cpar, out):
    """Compiled PD(+I) law; cpar = [K_p (6); K_d (6); K_i (6); zone (6); I_max (6); dt; frame],
    mem[0:6] the integral of the pose error (NED, or body for frame = 1)."""
    R = rzyx(y[9], y[10], y[11])
    Tt = tzyx(y[9], y[10])
    e = np.empty(6)
    err = np.empty(6)
    dt = cpar[30]
    for i in range(6):
        err[i] = ref[6 + i] - y[6 + i]
    # wrap the heading error so that a reference of 359 deg from 1 deg turns 2 deg, not 358
    err[5] = (err[5] + np.pi) % (2.0 * np.pi) - np.pi
    body = cpar[31] > 0.5
    if body:
        # the error in the body frame, J^-1 (eta_ref - eta): R^T e_p and T^-1 e_Theta
        ep0, ep1, ep2 = err[0], err[1], err[2]
        for i in range(3):
            err[i] = R[0, i] * ep0 + R[1, i] * ep1 + R[2, i] * ep2
        cph, sph = np.cos(y[9]), np.sin(y[9])
        cth, sth = np.cos(y[10]), np.sin(y[10])
        a0, a1, a2 = err[3], err[4], err[5]
        err[3] = a0 - sth * a2
        err[4] = cph * a1 + cth * sph * a2
        err[5] = -sph * a1 + cth * cph * a2
    for i in range(6):
        ki = cpar[12 + i]
        integ = 0.0
        if ki > 0.0:
            integ = ki * mem[i]
            lim = cpar[24 + i]
            if integ > lim:
                integ = lim
            elif integ < -lim:
                integ = -lim
        e[i] = cpar[i] * err[i] + integ
    if body:
        for i in range(6):
            out[i] = e[i] + cpar[6 + i] * (ref[i] - y[i])
    else:
        # J^T e with J = blkdiag(R, T_Theta)
        for i in range(3):
            out[i] = R[0, i] * e[0] + R[1, i] * e[1] + R[2, i] * e[2] + cpar[6 + i] * (ref[i] - y[i])
            out[3 + i] = (Tt[0, i] * e[3] + Tt[1, i] * e[4] + Tt[2, i] * e[5]
                          + cpar[9 + i] * (ref[3 + i] - y[3 + i]))
    # integrator update after the output (forward Euler), inside the zone only, clamped
    for i in range(6):
        ki = cpar[12 + i]
        if ki > 0.0 and abs(err[i]) < cpar[18 + i]:
            v = mem[i] + dt * err[i]
            cap = cpar[24 + i] / ki
            if v > cap:
                v = cap
            elif v < -cap:
                v = -cap
            mem[i] = v


@dataclass
class PDController:
    """Station-keeping PD(+I) on [nu; eta] producing tau_c (see module docstring).

    Parameters
    ----------
    Kp, Kd, Ki : (6,) diagonal gains on the NED pose error, the body velocity error and the
        integral of the pose error.
    zone, I_max : (6,) integration zone and clamp of the integral term (module docstring).
    dt : sample time of the integrator (s).
    frame : "ned" (Fossen's J^T K_p e, the default) or "body" (K_p J^-1 e: the gains act on the
        body-frame error; for a vehicle that controls only one of x, y, the NED error in the
        other cannot be acted on, so its gains must be those of the body axes).
    """

    Kp: np.ndarray
    Kd: np.ndarray
    Ki: np.ndarray = None
    zone: np.ndarray = None
    I_max: np.ndarray = None
    dt: float = 0.01
    frame: str = "ned"
    name: str = "pd"
    output_kind: str = "tau_c"
    _cpar: np.ndarray = field(init=False, repr=False)
    _mem: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.Kp = np.asarray(self.Kp, float).reshape(6)
        self.Kd = np.asarray(self.Kd, float).reshape(6)
        self.Ki = np.zeros(6) if self.Ki is None else np.asarray(self.Ki, float).reshape(6)
        self.zone = np.full(6, np.inf) if self.zone is None else np.asarray(self.zone, float).reshape(6)
        self.I_max = np.full(6, np.inf) if self.I_max is None else np.asarray(self.I_max, float).reshape(6)
        if self.frame not in ("ned", "body"):
            raise InputError(f"PDController: frame = {self.frame!r}; choose 'ned' or 'body'")
        self._cpar = np.concatenate([self.Kp, self.Kd, self.Ki, self.zone, self.I_max, [float(self.dt)],
                                     [1.0 if self.frame == "body" else 0.0]])
        self._mem = np.zeros(6)

    def reset(self) -> None:
        """Zero the integral."""
        self._mem[:] = 0.0

    def step(self, t, measurement, reference) -> np.ndarray:
        out = np.empty(6)
        pd_kernel_step(float(t), np.asarray(measurement, float), np.asarray(reference, float),
                       self._mem, self._cpar, out)
        return out

    def kernel(self):
        """(code, memory, parameters) for the compiled simulation loop."""
        return 1, self._mem.copy(), self._cpar.copy()  # KERNEL_CODES["pd"]


def pd_rule(plant, dt, integral: bool = True) -> dict:
    """Default gains on a vehicle plant: pole placement at the position bandwidth (module
    docstring), zone F / K_p and clamp F per controlled DOF; zeros elsewhere."""
    require_plant("pd_rule", plant)
    d = plant.data
    Kp, Ki, Kd = pid_pole_placement(d.mass, d.damping, d.stiffness, bandwidths(plant, dt).position, integral)
    return {"Kp": Kp, "Kd": Kd, "Ki": Ki}


@dataclass
class PDStationKeepingDesign(Design):
    """Design of the station-keeping PD(+I) (module docstring).

    Parameters
    ----------
    Kp, Kd, Ki : None, float or per controlled DOF (n,) or per DOF (6,)
        Gains; None takes `pd_rule` on a vehicle plant.  ``Ki = 0`` is the PD of paper 001.
    integral : bool
        With ``Ki`` None: whether the rule adds integral action (default True).
    zone, I_max : None or per DOF: the anti-windup of the module docstring (default F / K_p, F).
    frame : None, "ned" or "body" (`PDController`); None: "ned" when the vehicle controls both x
        and y (or neither), "body" when it controls only one of them.
    dt : sample time (s), required.
    reference_model : None, bool or ReferenceModel
        On a vehicle plant the set point is tracked through the reference model of the rule
        (`rovlab.control.reference_model`; None or True); False tracks the raw set point and
        keeps the compiled simulation path.

    Attributes (after `design`)
    ---------------------------
    params_ : the gains used, per DOF (6,); controller_ : PDController.
    """

    Kp: object = None
    Kd: object = None
    Ki: object = None
    integral: bool = True
    zone: object = None
    I_max: object = None
    frame: str | None = None
    dt: float | None = None
    reference_model: object = None

    params_: dict | None = field(default=None, init=False, repr=False)
    law_: object = field(default=None, init=False, repr=False)
    controller_: object = field(default=None, init=False, repr=False)

    def design(self, plant) -> "PDStationKeepingDesign":
        """Gains for the controlled DOFs of the vehicle plant ``plant``; returns self."""
        own = "PDStationKeepingDesign"
        dt = check_dt(own, self.dt)
        if not is_vehicle_plant(plant):
            if any(v is None for v in (self.Kp, self.Kd)):
                raise InputError(f"{own}: design on a vehicle plant (rovlab.linear.plants.velocity_plant) "
                                 "or give Kp and Kd for all six DOFs")
            idx, n, F = np.arange(6), 6, np.full(6, np.inf)
        else:
            idx, n = plant.channels.index, plant.n
            F = plant.data.force / (plant.data.thruster_gain or 1.0)
        g = fill_from_rule({"Kp": self.Kp, "Kd": self.Kd, "Ki": self.Ki}, plant,
                           lambda: pd_rule(plant, dt, bool(self.integral)))
        g["Ki"] = 0.0 if g["Ki"] is None else g["Ki"]
        full = {}
        for k in ("Kp", "Kd", "Ki"):
            a = np.asarray(g[k], float)
            if a.size == 6 and n != 6:
                full[k] = per_channel(own, k, a, 6, lower=0.0)
            else:
                v = np.zeros(6)
                v[idx] = per_channel(own, k, a, n, lower=0.0)
                full[k] = v
        Fa = np.full(6, np.inf)
        Fa[idx] = F
        with np.errstate(divide="ignore"):
            zone = np.where(full["Kp"] > 0, Fa / full["Kp"], np.inf) if self.zone is None else \
                per_channel(own, "zone", self.zone, 6, lower=0.0, strict=True, allow_inf=True)
        I_max = Fa if self.I_max is None else per_channel(own, "I_max", self.I_max, 6, lower=0.0,
                                                            strict=True, allow_inf=True)
        frame = self.frame
        if frame is None:
            frame = "body" if (0 in idx) != (1 in idx) else "ned"
        self.params_ = {**full, "zone": zone, "I_max": I_max, "frame": frame}
        self.law_ = PDController(full["Kp"], full["Kd"], full["Ki"], zone, I_max, dt, frame)
        self.controller_ = (with_reference(self.law_, plant, self.reference_model, dt)
                            if is_vehicle_plant(plant) else self.law_)
        return self
