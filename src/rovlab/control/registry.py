"""The controllers `rovlab simulate --controller NAME` can build for a vehicle, with demo gains.

The gains are demonstration tunings for the shipped RRC ROV II (chosen by hand for a stable,
saturation-limited station-keeping step; not the papers' values, which the text lost).  Each
entry builds a controller following `rovlab.control.base.Controller` for a vehicle and a
controller sample time.
"""

from __future__ import annotations

import numpy as np

from rovlab.errors import InputError


#: outer PD (position -> body-velocity command) of the cascades pd-hinf, pd-lqg-ltr and mpc.
#: Paper 001 prints Kp = Kd = 50 but not the units of its velocity command; with v_cmd in m/s
#: (rad/s) those gains need an inner loop slower than dt (1 + Kd) / 2 = 0.26 s and drive the
#: saturated H-infinity loop into a limit cycle, so the cascades share this slower outer loop
#: (first order, time constant (1 + Kd) / Kp = 3 s with a perfect inner loop).
OUTER_PD = {"Kp": 1.0, "Kd": 2.0}
#: thrust-rate bound of the MPC (N/s): paper 000's value is lost; a first-order thruster with
#: tau = 0.2 s reaches 70 N from rest at up to 350 N/s, and 200 N/s keeps the demand inside that.
MPC_RATE_LIMIT = 200.0
#: H-infinity controller order used at run time (paper 001 reduces its controller to 20)
HINF_ORDER = 20


def _outer_cascade(inner, name, dt, output_kind="tau_c"):
    """Outer PD position loop (`OUTER_PD`) around an inner velocity loop, on x, y, z, psi."""
    from rovlab.control.cascade import PDOuterCascade
    from rovlab.control.vehicle_channels import BodyFrameChannels

    cas = PDOuterCascade(inner=inner, dt=dt, measurement_rate=True, **OUTER_PD).design(4)
    return BodyFrameChannels(cas, name=name, output_kind=output_kind)


def _dofs_mass_damping(vehicle, dofs=(0, 1, 2, 5)):
    idx = list(dofs)
    return np.diag(vehicle.M)[idx], np.asarray(vehicle.params.Dl)[idx]


def build_controller(name: str, vehicle, dt: float):
    """A controller NAME for ``vehicle`` at sample time ``dt`` (see `CONTROLLERS`)."""
    from rovlab.control.pd import PDStationKeepingDesign
    from rovlab.control.vehicle_channels import BodyFrameChannels

    # the four thrusters share 70 N each; about twice that per DOF is the most any axis gets
    fmax = 2.0 * float(np.max(vehicle.allocation.f_max))
    if name == "pd":
        return PDStationKeepingDesign().design(None)
    if name == "pid":
        from rovlab.control.pid import PIDDesign

        d = PIDDesign(Kp=[150, 150, 150, 60], Ki=[15, 15, 15, 6], Kd=[250, 400, 400, 40], dt=dt,
                      umin=-fmax, umax=fmax, measurement_rate=True)
        return BodyFrameChannels(d.design(4), name="pid")
    if name == "p-pi":
        from rovlab.control.cascade import PPICascadeDesign

        d = PPICascadeDesign(Kp_pos=[0.6] * 4, Kp_vel=[300, 500, 500, 50], Ki_vel=[100, 150, 150, 15], dt=dt,
                             umin=-fmax, umax=fmax)
        return BodyFrameChannels(d.design(4), name="p-pi")
    if name == "smc":
        from rovlab.control.sliding_mode import SlidingModeDesign

        M, D = _dofs_mass_damping(vehicle)
        d = SlidingModeDesign(lam=[0.6] * 4, K=[60, 60, 60, 15], phi=[0.2] * 4, dt=dt, M=M, D=D,
                              measurement_rate=True, umax=fmax)
        return BodyFrameChannels(d.design(4), name="smc")
    if name == "fuzzy":
        from rovlab.control.fuzzy import FuzzyPDDesign

        d = FuzzyPDDesign(Ke=[1.0] * 4, Kde=[2.0] * 4, Ku=[100, 100, 100, 20], dt=dt, measurement_rate=True)
        return BodyFrameChannels(d.design(4), name="fuzzy")
    if name in ("pd-lqg-ltr", "pd-hinf", "mpc", "mpc-centralized"):
        return build_cascade(name, vehicle, dt)
    raise InputError(f"--controller: {name!r}; choose one of {', '.join(CONTROLLERS)}")


def build_cascade(name: str, vehicle, dt: float, *, return_design: bool = False):
    """The model-based cascades: outer PD (`OUTER_PD`) around a velocity loop designed on the
    Edmunds-scaled linear hover plant, with Pre/Post in the inner loop (paper 001 Fig. 15-16;
    paper 000's decentralized MPC).

    * ``pd-lqg-ltr``: LQG/LTR on the commanded forces X, Y, Z, N -> u, v, w, r (rho = 1e4).
    * ``pd-hinf``: mixed-sensitivity H-infinity (textbook weights, bandwidth 1 rad/s, 5 % gamma
      backoff) on the thrust demands -> u, v, w, r with the thruster lags as states, reduced to
      `HINF_ORDER` states by balanced truncation (the reduced loop is checked stable).
    * ``mpc`` / ``mpc-centralized``: Laguerre MPC per Edmunds block {u, r} | {v, w} of the thrust
      plant, or one MPC for all four; p = 2, N = 4, Tp = 3 s, R = 1, thrust within +-f_max and
      its rate within `MPC_RATE_LIMIT`.

    With ``return_design`` returns ``(controller, design)``, the design object holding the
    trailing-underscore results (gamma, closed-loop poles ...).
    """
    from rovlab.control.vehicle_channels import ScaledInner, actuated_edmunds

    if name == "pd-lqg-ltr":
        from rovlab.control.lqg_ltr import LQGLTRDesign

        Gs, sc = actuated_edmunds(vehicle)
        d = LQGLTRDesign(rho=1e4, dt=dt)
        d.design(Gs)
        ctrl = _outer_cascade(ScaledInner(d.controller_, sc), name, dt)
    elif name == "pd-hinf":
        from rovlab.control.hinf import HinfMixedSensitivityDesign, LTIController, \
            loop_transfer_matrices
        from rovlab.control.reduction import balanced_truncation

        Gs, sc = actuated_edmunds(vehicle, inputs="thrust")
        d = HinfMixedSensitivityDesign(weights="textbook", weight_options={"bandwidth": 1.0},
                                       gamma_backoff=0.05, dt=dt)
        d.design(Gs)
        K = d.K_
        if K.nstates > HINF_ORDER:
            K = balanced_truncation(K, HINF_ORDER)
            poles = loop_transfer_matrices(d.G_, K)["poles"]
            if poles.size and np.max(poles.real) >= 0:
                from rovlab.errors import DesignError

                raise DesignError(f"pd-hinf: the loop with the controller reduced to {HINF_ORDER} "
                                  f"states is unstable (pole at {poles[np.argmax(poles.real)]:.3g})")
        d.reduced_K_ = K
        inner = ScaledInner(LTIController(K, dt, name="hinf", output_kind="thrust"), sc)
        ctrl = _outer_cascade(inner, name, dt, output_kind="thrust")
    elif name in ("mpc", "mpc-centralized"):
        from rovlab.control.decentralized_mpc import DecentralizedMPCDesign
        from rovlab.control.laguerre_mpc import LaguerreMPCDesign
        from rovlab.control.vehicle_channels import thrust_velocity_plant

        _, sc = actuated_edmunds(vehicle, inputs="thrust")
        al = vehicle.allocation
        d = DecentralizedMPCDesign(
            scaling=sc, mpc=LaguerreMPCDesign(p=2.0, N=4, Tp=3.0, R=1.0, dt=dt),
            mode="decentralized" if name == "mpc" else "centralized",
            umin=np.asarray(al.f_min, float), umax=np.asarray(al.f_max, float),
            dumin=-MPC_RATE_LIMIT, dumax=MPC_RATE_LIMIT)
        inner = d.design(thrust_velocity_plant(vehicle))
        ctrl = _outer_cascade(inner, name, dt, output_kind="thrust")
    else:
        raise InputError(f"build_cascade: {name!r} is not a cascade")
    return (ctrl, d) if return_design else ctrl


#: every closed-loop controller of `rovlab simulate --controller`
CONTROLLERS = ("mpc", "mpc-centralized", "pd-hinf", "pd-lqg-ltr", "pd", "pid", "p-pi", "smc", "fuzzy")
