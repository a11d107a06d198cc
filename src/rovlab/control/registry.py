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


def _outer_cascade(inner, name, dt, output_kind="tau_c", outer=None):
    """Outer PD position loop (`OUTER_PD`) around an inner velocity loop, on x, y, z, psi."""
    from rovlab.control.cascade import PDOuterCascade
    from rovlab.control.vehicle_channels import BodyFrameChannels

    cas = PDOuterCascade(inner=inner, dt=dt, measurement_rate=True, **(outer or OUTER_PD)).design(4)
    return BodyFrameChannels(cas, name=name, output_kind=output_kind)


def _dofs_mass_damping(vehicle, dofs=(0, 1, 2, 5)):
    idx = list(dofs)
    return np.diag(vehicle.M)[idx], np.asarray(vehicle.params.Dl)[idx]


#: the demo design parameters of every controller; `build_controller(..., params=...)` overrides
#: them by name (a scalar sets every channel, a list gives one value per channel x, y, z, psi)
DEFAULTS = {
    "pd": {},
    "pid": {"Kp": [150, 150, 150, 60], "Ki": [15, 15, 15, 6], "Kd": [250, 400, 400, 40]},
    "p-pi": {"Kp_pos": [0.6] * 4, "Kp_vel": [300, 500, 500, 50], "Ki_vel": [100, 150, 150, 15]},
    "smc": {"lam": [0.6] * 4, "K": [60, 60, 60, 15], "phi": [0.2] * 4},
    "fuzzy": {"Ke": [1.0] * 4, "Kde": [2.0] * 4, "Ku": [100, 100, 100, 20]},
    "pd-lqg-ltr": {"rho": 1e4, **OUTER_PD},
    "pd-hinf": {"bandwidth": 1.0, "order": HINF_ORDER, **OUTER_PD},
    "mpc": {"p": 2.0, "N": 4, "Tp": 3.0, "alpha": 0.0, "beta": 0.0, "R": 1.0,
            "rate_limit": MPC_RATE_LIMIT, **OUTER_PD},
}
DEFAULTS["mpc-centralized"] = dict(DEFAULTS["mpc"])
# paper 000's MPC as it runs there: a velocity controller (set points on u, v, w, r), no position loop
DEFAULTS["mpc-velocity"] = {k: v for k, v in DEFAULTS["mpc"].items() if k not in OUTER_PD}


def controller_parameters(name: str, params: dict | None = None) -> dict:
    """The design parameters of controller ``name``: `DEFAULTS` with ``params`` applied.

    Raises
    ------
    InputError
        Unknown controller or parameter (the message lists the valid names).
    """
    if name not in DEFAULTS:
        raise InputError(f"--controller: {name!r}; choose one of {', '.join(CONTROLLERS)}")
    out = dict(DEFAULTS[name])
    for k, v in (params or {}).items():
        if k not in out:
            known = ", ".join(out) or "none"
            raise InputError(f"controller {name!r}: unknown parameter {k!r} (parameters: {known})")
        base = out[k]
        if isinstance(base, list):
            arr = np.atleast_1d(np.asarray(v, float))
            if arr.size == 1:
                arr = np.full(len(base), float(arr[0]))
            if arr.size != len(base) or not np.all(np.isfinite(arr)):
                raise InputError(f"controller {name!r}: {k} needs one number or {len(base)} finite "
                                 f"numbers (x, y, z, psi), got {v!r}")
            out[k] = arr.tolist()
        else:
            try:
                val = type(base)(v)
            except (TypeError, ValueError):
                raise InputError(f"controller {name!r}: {k} = {v!r} is not a number") from None
            if isinstance(base, int) and val != v:
                raise InputError(f"controller {name!r}: {k} must be a whole number, got {v!r}")
            out[k] = val
    return out


def build_controller(name: str, vehicle, dt: float, params: dict | None = None):
    """A controller NAME for ``vehicle`` at sample time ``dt`` (see `CONTROLLERS`).

    ``params`` overrides the demo design parameters (`DEFAULTS`; `controller_parameters`).
    """
    from rovlab.control.pd import PDStationKeepingDesign
    from rovlab.control.vehicle_channels import BodyFrameChannels

    g = controller_parameters(name, params)
    # the four thrusters share 70 N each; about twice that per DOF is the most any axis gets
    fmax = 2.0 * float(np.max(vehicle.allocation.f_max))
    if name == "pd":
        return PDStationKeepingDesign().design(None)
    if name == "pid":
        from rovlab.control.pid import PIDDesign

        d = PIDDesign(Kp=g["Kp"], Ki=g["Ki"], Kd=g["Kd"], dt=dt, umin=-fmax, umax=fmax, measurement_rate=True)
        return BodyFrameChannels(d.design(4), name="pid")
    if name == "p-pi":
        from rovlab.control.cascade import PPICascadeDesign

        d = PPICascadeDesign(Kp_pos=g["Kp_pos"], Kp_vel=g["Kp_vel"], Ki_vel=g["Ki_vel"], dt=dt,
                             umin=-fmax, umax=fmax)
        return BodyFrameChannels(d.design(4), name="p-pi")
    if name == "smc":
        from rovlab.control.sliding_mode import SlidingModeDesign

        M, D = _dofs_mass_damping(vehicle)
        d = SlidingModeDesign(lam=g["lam"], K=g["K"], phi=g["phi"], dt=dt, M=M, D=D,
                              measurement_rate=True, umax=fmax)
        return BodyFrameChannels(d.design(4), name="smc")
    if name == "fuzzy":
        from rovlab.control.fuzzy import FuzzyPDDesign

        d = FuzzyPDDesign(Ke=g["Ke"], Kde=g["Kde"], Ku=g["Ku"], dt=dt, measurement_rate=True)
        return BodyFrameChannels(d.design(4), name="fuzzy")
    if name == "mpc-velocity":
        from rovlab.control.vehicle_channels import VelocityChannels, actuated_edmunds, thrust_velocity_plant

        _, sc = actuated_edmunds(vehicle, inputs="thrust")
        d = velocity_mpc_design(vehicle, sc, dt, **g)
        return VelocityChannels(d.design(thrust_velocity_plant(vehicle)), name="mpc-velocity")
    return build_cascade(name, vehicle, dt, params=params)


def build_cascade(name: str, vehicle, dt: float, *, return_design: bool = False, params: dict | None = None):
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

    if name not in ("pd-lqg-ltr", "pd-hinf", "mpc", "mpc-centralized"):
        raise InputError(f"build_cascade: {name!r} is not a cascade")
    g = controller_parameters(name, params)
    outer = {"Kp": g["Kp"], "Kd": g["Kd"]}
    if name == "pd-lqg-ltr":
        from rovlab.control.lqg_ltr import LQGLTRDesign

        Gs, sc = actuated_edmunds(vehicle)
        d = LQGLTRDesign(rho=g["rho"], dt=dt)
        d.design(Gs)
        ctrl = _outer_cascade(ScaledInner(d.controller_, sc), name, dt, outer=outer)
    elif name == "pd-hinf":
        from rovlab.control.hinf import HinfMixedSensitivityDesign, LTIController, \
            loop_transfer_matrices
        from rovlab.control.reduction import balanced_truncation

        Gs, sc = actuated_edmunds(vehicle, inputs="thrust")
        d = HinfMixedSensitivityDesign(weights="textbook", weight_options={"bandwidth": g["bandwidth"]},
                                       gamma_backoff=0.05, dt=dt)
        d.design(Gs)
        K = d.K_
        order = g["order"]
        if K.nstates > order:
            K = balanced_truncation(K, order)
            poles = loop_transfer_matrices(d.G_, K)["poles"]
            if poles.size and np.max(poles.real) >= 0:
                from rovlab.errors import DesignError

                raise DesignError(f"pd-hinf: the loop with the controller reduced to {order} "
                                  f"states is unstable (pole at {poles[np.argmax(poles.real)]:.3g})")
        d.reduced_K_ = K
        inner = ScaledInner(LTIController(K, dt, name="hinf", output_kind="thrust"), sc)
        ctrl = _outer_cascade(inner, name, dt, output_kind="thrust", outer=outer)
    else:  # mpc, mpc-centralized
        from rovlab.control.vehicle_channels import thrust_velocity_plant

        _, sc = actuated_edmunds(vehicle, inputs="thrust")
        d = velocity_mpc_design(vehicle, sc, dt, mode="decentralized" if name == "mpc" else "centralized",
                                **{k: g[k] for k in ("p", "N", "Tp", "alpha", "beta", "R", "rate_limit")})
        inner = d.design(thrust_velocity_plant(vehicle))
        ctrl = _outer_cascade(inner, name, dt, output_kind="thrust", outer=outer)
    return (ctrl, d) if return_design else ctrl


def velocity_mpc_design(vehicle, scaling, dt, *, mode="decentralized", p=2.0, N=4, Tp=3.0, alpha=0.0,
                        beta=0.0, R=1.0, rate_limit=MPC_RATE_LIMIT, blocks=None):
    """The Laguerre MPC design of the u, v, w, r velocity loop on the thrust plant.

    One MPC per block of ``scaling`` (Edmunds: {u, r} <- {T1, T2} | {v, w} <- {T3, T4}) or one for
    all (``mode="centralized"``); thrust within the vehicle's limits, its rate within
    ``rate_limit`` (N/s).  ``blocks`` overrides the scaling's (for scalings that define none).
    """
    from rovlab.control.decentralized_mpc import DecentralizedMPCDesign
    from rovlab.control.laguerre_mpc import LaguerreMPCDesign

    al = vehicle.allocation
    return DecentralizedMPCDesign(
        scaling=scaling, mpc=LaguerreMPCDesign(p=p, N=N, Tp=Tp, alpha=alpha, beta=beta, R=R, dt=dt),
        mode=mode, blocks=blocks, umin=np.asarray(al.f_min, float), umax=np.asarray(al.f_max, float),
        dumin=-rate_limit, dumax=rate_limit)


#: every closed-loop controller of `rovlab simulate --controller`
CONTROLLERS = ("mpc", "mpc-centralized", "pd-hinf", "pd-lqg-ltr", "pd", "pid", "p-pi", "smc", "fuzzy",
               "mpc-velocity")
#: the ones that track the scenario's velocity reference nu_ref and leave the position free
VELOCITY_CONTROLLERS = ("mpc-velocity",)
