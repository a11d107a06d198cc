"""Reference model: the set point through a velocity- and acceleration-limited filter.

A station-keeping step is not flown as a step: the position loops track a smooth reference
``eta_d(t)`` that moves towards the set point no faster than the vehicle may move (Fossen 2021
sec 12.1.1: a mass-damper-spring reference model with velocity and acceleration saturating
elements, Fig. 12.3).  Per controlled DOF, sampled at the controller's ``dt``::

    a   = sat_a( w^2 (r - x) - 2 zeta w v )       (r - x wrapped for the heading)
    v  <- sat_v( v + a dt )
    x  <- x + v dt

critically damped (zeta = 1) with the position bandwidth ``w``.  The reference starts where the
vehicle is (``x`` = the measured pose, ``v`` = 0) at the first sample after `reset`, so an
initial offset is also taken smoothly.  The controller then sees small errors and stays within
its linear range; the limits come from the vehicle (`rovlab.control.tuning`: the speed the thrust
and the attitude coupling allow, half the acceleration the thrust gives) so that a large step
neither saturates the thrusters for long nor tilts the vehicle.

`ReferenceFiltered` puts a reference model in front of any vehicle controller: the pose
reference of the controlled DOFs becomes ``eta_d``, and their velocity reference the body
velocity of the reference path, ``nu_d = J(eta)^-1 eta_d_dot`` (velocity feed-forward for the
derivative terms); the other DOFs keep the scenario's references.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from rovlab._validate import check_dt, per_channel
from rovlab.errors import InputError
from rovlab.kinematics import fill_rzyx, rzyx, tzyx
from rovlab.signals import Channels


#: sizes of the compiled reference model's parameters ([on, bandwidth, speed limit, accel limit]
#: per DOF, dt) and memory ([x, v] per DOF, started)
N_PARAMS = 25
N_MEMORY = 13


@njit(cache=True, inline="always")
def reference_kernel_step(y, ref, mem, cpar, out):
    """`ReferenceFiltered.step`'s reference for a compiled law: ``out`` (12,) is ``ref`` with the
    channels' pose replaced by the model's path and their velocity reference by its body velocity.

    cpar = [on (6: 1 for a channel) | bandwidth (6) | speed limit (6) | accel limit (6) | dt],
    mem = [x (6) | v (6) | started].  The same arithmetic as `ReferenceModel.update`; the body
    velocity of the path takes T_Theta^-1 in closed form where the Python path solves with LAPACK
    (the two agree to round-off).
    """
    dt = cpar[24]
    if mem[12] == 0.0:
        for i in range(6):
            if cpar[i] > 0.5:
                mem[i] = y[6 + i]
                mem[6 + i] = 0.0
        mem[12] = 1.0
    for i in range(12):
        out[i] = ref[i]
    for i in range(6):
        if cpar[i] > 0.5:
            w = cpar[6 + i]
            err = ref[6 + i] - mem[i]
            if i == 5:
                err = (err + np.pi) % (2 * np.pi) - np.pi
            a = min(max(w * w * err - 2.0 * w * mem[6 + i], -cpar[18 + i]), cpar[18 + i])
            v = min(max(mem[6 + i] + a * dt, -cpar[12 + i]), cpar[12 + i])
            mem[6 + i] = v
            mem[i] = mem[i] + v * dt
            out[6 + i] = mem[i]
    _add_path_velocity(y, mem, cpar, out)


@njit(cache=True, inline="always")
def _add_path_velocity(y, mem, cpar, out):
    """out[channels] += J(eta)^-1 eta_d_dot: R^T on the linear part, T_Theta^-1 on the angles."""
    cph, sph = np.cos(y[9]), np.sin(y[9])
    cth, sth = np.cos(y[10]), np.sin(y[10])
    cps, sps = np.cos(y[11]), np.sin(y[11])
    e = np.empty(6)
    for i in range(6):
        e[i] = mem[6 + i] if cpar[i] > 0.5 else 0.0
    R = np.empty((3, 3))
    fill_rzyx(cph, sph, cth, sth, cps, sps, R)
    nud = np.empty(6)
    for i in range(3):
        nud[i] = R[0, i] * e[0] + R[1, i] * e[1] + R[2, i] * e[2]
    nud[3] = e[3] - sth * e[5]
    nud[4] = cph * e[4] + cth * sph * e[5]
    nud[5] = -sph * e[4] + cth * cph * e[5]
    for i in range(6):
        if cpar[i] > 0.5:
            out[i] = out[i] + nud[i]


@dataclass
class ReferenceModel:
    """Per-channel reference model (module docstring).

    Parameters
    ----------
    channels : Channels
    bandwidth : (n,) rad/s, > 0
    speed_limit, accel_limit : (n,) > 0 (inf: none), in the channels' units (m/s, rad/s; m/s^2)
    dt : sample time (s)
    """

    channels: Channels
    bandwidth: object
    speed_limit: object
    accel_limit: object
    dt: float

    def __post_init__(self):
        own = "ReferenceModel"
        n = self.channels.n
        self.dt = check_dt(own, self.dt)
        self.bandwidth = per_channel(own, "bandwidth", self.bandwidth, n, lower=0.0, strict=True)
        self.speed_limit = per_channel(own, "speed_limit", self.speed_limit, n, lower=0.0, strict=True,
                                       allow_inf=True)
        self.accel_limit = per_channel(own, "accel_limit", self.accel_limit, n, lower=0.0, strict=True,
                                       allow_inf=True)
        if np.any(self.bandwidth * self.dt > 1.0):
            raise InputError(f"{own}: bandwidth {self.bandwidth} x dt {self.dt} > 1; the sampled filter "
                             "would not be critically damped: lower the bandwidth or the sample time")
        self._idx = self.channels.index
        self._heading = self._idx == 5
        self._x = np.zeros(n)
        self._v = np.zeros(n)
        self._started = False

    def reset(self) -> None:
        self._started = False

    def update(self, eta, r) -> tuple[np.ndarray, np.ndarray]:
        """One sample: measured pose ``eta`` (6,), set point ``r`` (6,) -> (eta_d, eta_d_dot) of
        the channels (n,)."""
        target = np.asarray(r, float)[self._idx]
        if not self._started:
            self._x[:] = np.asarray(eta, float)[self._idx]
            self._v[:] = 0.0
            self._started = True
        w = self.bandwidth
        err = target - self._x
        err[self._heading] = (err[self._heading] + np.pi) % (2 * np.pi) - np.pi
        a = np.clip(w * w * err - 2.0 * w * self._v, -self.accel_limit, self.accel_limit)
        self._v = np.clip(self._v + a * self.dt, -self.speed_limit, self.speed_limit)
        self._x = self._x + self._v * self.dt
        return self._x.copy(), self._v.copy()

    def kernel_parameters(self) -> np.ndarray:
        """The model as `reference_kernel_step`'s parameters (`N_PARAMS`)."""
        par = np.zeros(N_PARAMS)
        par[24] = self.dt
        for k, i in enumerate(self._idx):
            par[i] = 1.0
            par[6 + i] = self.bandwidth[k]
            par[12 + i] = self.speed_limit[k]
            par[18 + i] = self.accel_limit[k]
        return par

    def to_dict(self) -> dict:
        return {"bandwidth": self.bandwidth.tolist(), "speed_limit": self.speed_limit.tolist(),
                "accel_limit": self.accel_limit.tolist()}


class ReferenceFiltered:
    """A vehicle controller tracking the reference model's path instead of the raw set point."""

    def __init__(self, inner, model: ReferenceModel):
        self.inner = inner
        self.model = model
        self.output_kind = inner.output_kind
        self.name = getattr(inner, "name", "controller")
        if hasattr(inner, "kernel"):
            # compiled when the inner law is (the simulator asks hasattr(controller, "kernel"))
            self.kernel = self._kernel

    def reset(self) -> None:
        self.inner.reset()
        self.model.reset()

    def step(self, t, measurement, reference) -> np.ndarray:
        y = np.asarray(measurement, float)
        ref = np.array(reference, dtype=float)
        eta = y[6:12]
        x, v = self.model.update(eta, ref[6:12])
        idx = self.model.channels.index
        ref[6 + idx] = x
        # body velocity of the reference path: nu_d = J(eta)^-1 eta_d_dot (channels only)
        etadot = np.zeros(6)
        etadot[idx] = v
        R = rzyx.py_func(eta[3], eta[4], eta[5])
        T = tzyx.py_func(eta[3], eta[4])
        nud = np.concatenate([R.T @ etadot[0:3], np.linalg.solve(T, etadot[3:6])])
        ref[idx] = ref[idx] + nud[idx]
        return self.inner.step(t, y, ref)

    def _kernel(self):
        """(code, memory, parameters) for the compiled loop when the inner law has one: the inner
        law's code plus `rovlab.control.kernels.REFERENCE`, the model's memory and parameters
        first (`reference_kernel_step`)."""
        from rovlab.control.kernels import REFERENCE

        code, mem, par = self.inner.kernel()
        if int(code) >= REFERENCE:
            raise NotImplementedError("a reference model in front of a reference-filtered law")
        return (int(code) + REFERENCE, np.concatenate([np.zeros(N_MEMORY), np.asarray(mem, float)]),
                np.concatenate([self.model.kernel_parameters(), np.asarray(par, float)]))
