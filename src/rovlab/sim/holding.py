"""What holding a scenario's set point asks of the thrusters, beside what they can deliver.

At rest at the set point ``eta_ref`` the thrusters must supply, in steady state, the generalised
force that balances everything else acting on the vehicle there (Fossen 2021 eq 10.137 with
nu = 0, nu_dot = 0):

    tau_hold = -M nu_dot(x_ref, f = 0) = C(nu_r) nu_r + D(nu_r) nu_r + g(eta_ref) - tau_ext - tau_tether,
    nu_r = -[R(eta_ref)^T v_c^n; 0]

the current's drag and Munk moment, the net buoyancy, an external wrench and, with the boat
drifted, the tether.  It is evaluated with the vehicle model itself (`Vehicle.f`), so nothing is
approximated twice.  For each controlled DOF the demand is compared with the thrusters' capacity
in that DOF (`ThrustAllocator.capacity`, times the thrusters' DC gain), and the controlled
demand as a whole with what the vehicle's own allocation delivers (`joint_utilisation`).  An uncontrolled roll or
pitch is held by the hydrostatic stiffness k (the restoring Jacobian, z_G W - z_B B upright) alone: its static tilt is
``(c . F - tau_hold) / k`` with ``c . F`` the moment the pseudo-inverse allocation of the
controlled forces F produces in it (the RRC ROV II's inclined thrusters roll it as they push it
sideways).  An uncontrolled translation or heading with a demand drifts.

`holding_demand` reports each of these as a problem in words; ``rovlab simulate`` prints them
before the run and keeps them in metrics.json, so a current beyond the thrust is named rather
than discovered as a divergence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rovlab.linear.plants import channel_data, top_speed
from rovlab.signals import DOF_WORDS, ETA_NAMES, TAU_UNITS

#: roll and pitch beyond this (deg) are a problem, as in the verdict of `rovlab.metrics.performance`
TILT_LIMIT_DEG = 20.0
#: a steady demand above this fraction of a DOF's capacity leaves the loops too little to work with
THRUST_MARGIN = 0.9


@dataclass(frozen=True)
class HoldingDemand:
    """The steady force that holds the set point and what the vehicle can deliver.

    Attributes
    ----------
    force : (6,) ndarray
        tau_hold (N, N m), body axes X Y Z K M N.
    controlled : tuple of int
        The controlled DOFs.
    lo, hi : (n,) ndarray
        The thrusters' capacity in each controlled DOF (the others at zero).
    tilt : dict
        Estimated static roll / pitch (rad) of an uncontrolled, self-righting roll or pitch.
    problems : tuple of str
        What the vehicle cannot serve, in words (empty when it can).
    utilisation : float
        The fraction of the thrusters' joint capability the controlled demand uses
        (`joint_utilisation`; > 1: beyond it).
    """

    force: np.ndarray
    controlled: tuple
    lo: np.ndarray
    hi: np.ndarray
    tilt: dict
    problems: tuple
    utilisation: float = 0.0

    def to_dict(self) -> dict:
        return {"force": dict(zip(("X", "Y", "Z", "K", "M", "N"), map(float, self.force))),
                "capacity": {ETA_NAMES[i]: [float(a), float(b)] for i, a, b in zip(self.controlled, self.lo, self.hi)},
                "tilt_deg": {k: float(np.degrees(v)) for k, v in self.tilt.items()},
                "utilisation": float(self.utilisation),
                "problems": list(self.problems)}


def holding_demand(vehicle, scenario, *, eta=None, tilt_limit_deg: float = TILT_LIMIT_DEG,
                   margin: float = THRUST_MARGIN) -> HoldingDemand:
    """The steady thrust demand of holding ``scenario``'s set point (module docstring).

    A demand above ``margin`` of a controlled DOF's capacity is a problem too: the loops then
    have almost nothing left for the transient.

    Evaluated at the end of the scenario's disturbances (the boat at its final drift), at rest at
    ``eta`` (default the scenario's set point; a velocity loop holding nu = 0 stays at its start).
    """
    return _holding_demand(vehicle, scenario, eta, tilt_limit_deg, margin, channel_data(vehicle, vehicle.channels))


def _holding_demand(vehicle, scenario, eta, tilt_limit_deg, margin, data, exact_joint: bool = True) -> HoldingDemand:
    """`holding_demand` with the vehicle's `channel_data` given (it does not depend on the
    scenario); ``exact_joint=False`` only tells whether the thrusters meet the demand jointly
    (utilisation 0 if they do, inf if not: one allocation instead of a bisection)."""
    x = vehicle.zero_state()
    x[6:12] = np.asarray(scenario.eta_ref if eta is None else eta, float)
    # the last sample only (the whole run's disturbances of a 1e7-sample scenario are 0.9 GB)
    d = np.asarray(scenario.disturbances(scenario.n_samples - 1)[-1], float)
    nu_dot = vehicle.f(0.0, x, np.zeros(vehicle.n_thrusters), d)[:6]
    tau = -np.asarray(vehicle.M, float) @ nu_dot
    tau[np.abs(tau) < 1e-9 * max(1.0, float(np.abs(tau).max()))] = 0.0
    ch = vehicle.channels
    idx = ch.index
    lo, hi = data.force_min, data.force_max   # capacity, stiffness and thrust-moment of the channels
    problems = []
    for k, i in enumerate(ch.dofs):
        limit = hi[k] if tau[i] > 0 else lo[k]
        if not lo[k] - 1e-9 <= tau[i] <= hi[k] + 1e-9:
            problems.append(f"holding the set point needs {tau[i]:.3g} {TAU_UNITS[i]} in {ETA_NAMES[i]} "
                            f"({DOF_WORDS[i]}); the thrusters deliver {lo[k]:.3g}..{hi[k]:.3g} {TAU_UNITS[i]}")
        elif abs(tau[i]) > margin * abs(limit):
            # within the limits but with almost nothing left for the loops to reject the transient
            # (being swept downstream at first) or to trim the attitude with
            problems.append(f"holding the set point takes {100 * tau[i] / limit:.0f} % of the thrust in "
                            f"{ETA_NAMES[i]} ({tau[i]:.3g} of {limit:.3g} {TAU_UNITS[i]}): little is left for control")
    # the controlled DOFs together: channels that share thrusters (the RRC ROV II's inclined pair
    # serves both sway and heave) can each be within their own capacity and still exceed the
    # thrusters jointly; what fraction of the vehicle's allocation the demand uses
    use = joint_utilisation(vehicle, tau) if exact_joint else (0.0 if _jointly_met(vehicle, tau) else np.inf)
    if not problems and use > margin:
        problems.append(f"holding the set point needs {_forces(tau, ch)} together, {100 * use:.0f} % of "
                        "what the thrusters deliver jointly" + ("" if use > 1.0 else ": little is left for control"))
    # uncontrolled roll / pitch: held by the hydrostatic stiffness against the current's moment
    # and the moment the allocated thrust itself produces there
    F = np.clip(tau[idx], lo, hi)
    tilt = {}
    for j, dof in enumerate((3, 4)):
        k = float(data.attitude_stiffness[j])
        if dof in ch.dofs or k <= 0:
            continue
        c = np.asarray(data.moment_per_force)[j]
        ang = float((c @ F - tau[dof]) / k)
        tilt[ETA_NAMES[dof]] = ang
        if abs(ang) > np.radians(tilt_limit_deg):
            pushing = [ETA_NAMES[i] for i, m in zip(ch.dofs, c * F) if abs(m) > 1e-9]
            why = "the external moment" + (f" and the thrust holding {', '.join(pushing)}" if pushing else "")
            problems.append(f"holding the set point tilts the uncontrolled {DOF_WORDS[dof]} by about "
                            f"{np.degrees(ang):.0f} deg (static estimate, beyond {tilt_limit_deg:g} deg): {why} "
                            f"outweigh the righting stiffness {k:.3g} N m/rad")
    p = vehicle.params
    for i in ch.uncontrolled:
        if i in (3, 4) or abs(tau[i]) <= 1e-9:
            continue
        speed = float(top_speed(p.Dl[i], p.Dq[i], abs(tau[i])))
        problems.append(f"the vehicle does not control {ETA_NAMES[i]} ({DOF_WORDS[i]}), where holding the set "
                        f"point needs {tau[i]:.3g} {TAU_UNITS[i]}: it drifts there (about {speed:.2g} "
                        f"{'m/s' if i < 3 else 'rad/s'} against its damping)")
    return HoldingDemand(tau, ch.dofs, lo, hi, tilt, tuple(problems), use)


def _forces(tau, ch) -> str:
    return ", ".join(f"{tau[i]:.3g} {TAU_UNITS[i]} in {ETA_NAMES[i]}" for i in ch.dofs if tau[i] != 0.0)


def _allocation_demand(vehicle, tau):
    """The thrust-side demand of ``tau`` in the controlled DOFs (the thrusters' DC gain taken out)."""
    t = np.zeros(6)
    idx = vehicle.channels.index
    t[idx] = np.asarray(tau, float)[idx] / vehicle.thruster_dc_gain
    return t


def _jointly_met(vehicle, tau) -> bool:
    """The vehicle's allocation meets ``tau`` without a shortfall (`joint_utilisation` <= 1)."""
    t = _allocation_demand(vehicle, tau)
    return not np.any(t) or not vehicle.allocator.solve(t).limited


def joint_utilisation(vehicle, tau, tol: float = 1e-3) -> float:
    """1 / the largest s for which the vehicle's own allocation meets ``s tau`` (in the
    controlled DOFs, the thrusters' DC gain included) without a shortfall: 0.5 means the
    thrusters could deliver twice the demand, > 1 that they cannot deliver it.  Bisection on s
    (the allocation is a box-constrained least squares, so feasibility is monotone in s)."""
    t = _allocation_demand(vehicle, tau)
    if not np.any(t):
        return 0.0
    al = vehicle.allocator

    def ok(scale):
        return not al.solve(scale * t).limited

    hi = 1.0
    while ok(hi) and hi < 1e6:
        hi *= 2.0
    lo = hi / 2.0 if hi > 1.0 else 0.0
    if hi == 1.0 and not ok(1.0):
        lo = 0.0
    while hi - lo > tol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return 1.0 / lo if lo > 0 else np.inf


@dataclass(frozen=True)
class StationKeepingLimit:
    """The fastest steady current the vehicle can hold station in (`station_keeping_limit`).

    Attributes
    ----------
    speed : float
        m/s; the largest current speed at which the steady holding force is within the thrusters'
        capacity (per DOF and jointly) and leaves an uncontrolled roll / pitch within the tilt limit.
    cause : str
        What binds just above ``speed``, in words (empty when ``speed`` is the search's upper end).
    heading : float
        The vehicle's heading (rad) the limit is for.
    demand : HoldingDemand
        The holding demand just above the limit (None when not reached).
    """

    speed: float
    cause: str
    heading: float
    demand: HoldingDemand | None = None

    def to_dict(self) -> dict:
        return {"speed": float(self.speed), "cause": self.cause, "heading_deg": float(np.degrees(self.heading))}


def _holdable(hd: HoldingDemand, tilt_limit: float) -> str:
    """"" when the holding demand ``hd`` can be served, else what fails first, in words."""
    tau = hd.force
    for k, i in enumerate(hd.controlled):
        if not hd.lo[k] - 1e-9 <= tau[i] <= hd.hi[k] + 1e-9:
            return (f"{ETA_NAMES[i]} ({DOF_WORDS[i]}) needs {tau[i]:.3g} {TAU_UNITS[i]}, beyond the "
                    f"{hd.lo[k]:.3g}..{hd.hi[k]:.3g} {TAU_UNITS[i]} the thrusters deliver")
    if hd.utilisation > 1.0:
        shared = ", ".join(f"{ETA_NAMES[i]} {tau[i]:.3g} {TAU_UNITS[i]}" for i in hd.controlled if abs(tau[i]) > 1e-9)
        return f"the thrusters cannot deliver {shared} together ({100 * hd.utilisation:.0f} % of their joint capability)"
    for name, ang in hd.tilt.items():
        if abs(ang) > tilt_limit:
            return (f"the uncontrolled {name} tilts {np.degrees(ang):.1f} deg (beyond {np.degrees(tilt_limit):g} deg) "
                    "under the current's moment and the moment of the thrust holding station")
    for i in range(6):
        if i not in hd.controlled and i not in (3, 4) and abs(tau[i]) > 1e-9:
            return f"the vehicle does not control {ETA_NAMES[i]} ({DOF_WORDS[i]}), where the current pushes it"
    return ""


def station_keeping_limit(vehicle, attack: float, sideslip: float, *, heading: float = 0.0,
                          depth: float = 0.0, max_speed: float = 10.0, tol: float = 1e-3,
                          tilt_limit_deg: float = TILT_LIMIT_DEG) -> StationKeepingLimit:
    """The fastest steady current (attack, sideslip, constant in NED) in which ``vehicle`` can
    hold station at ``heading``, for lack of thrust (`holding_demand`, Fossen 2021 eq 10.137 at
    rest).

    Bisection on the speed: the holding force grows monotonically with the current (drag and
    Munk moment), so feasibility is lost once.  This is the limit a controller meets before any
    loop-stability question arises: beyond it no controller can hold the vehicle still.

    Parameters
    ----------
    vehicle : Vehicle
    attack, sideslip : float
        Current direction (rad), as in `rovlab.sim.scenario.Scenario.current`.
    heading : float
        The vehicle's heading psi (rad).
    depth : float
        The station's depth z (m).
    max_speed : float
        Upper end of the search (m/s).
    tol : float
        Bisection tolerance (m/s).
    tilt_limit_deg : float
        Largest static tilt of an uncontrolled roll / pitch accepted (deg).

    Returns
    -------
    StationKeepingLimit
    """
    from rovlab.sim.scenario import Scenario

    lim = np.radians(tilt_limit_deg)
    eta = (0.0, 0.0, float(depth), 0.0, 0.0, float(heading))

    data = channel_data(vehicle, vehicle.channels)

    def demand(s, exact=True):
        sc = Scenario(duration=1.0, eta_ref=eta, current=(float(s), float(attack), float(sideslip)))
        return _holding_demand(vehicle, sc, None, tilt_limit_deg, 1.0, data, exact)

    hd = demand(0.0)
    why = _holdable(hd, lim)
    if why:
        return StationKeepingLimit(0.0, f"without current already: {why}", float(heading), hd)
    hd_top = demand(max_speed)
    if not _holdable(hd_top, lim):
        return StationKeepingLimit(float(max_speed), "", float(heading), None)
    lo, hi, hd_hi = 0.0, float(max_speed), hd_top
    # the bisection asks only whether each speed is held (joint feasibility: one allocation);
    # the demand just above the limit is then described in full
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if not _holdable(demand(mid, exact=False), lim):
            lo = mid
        else:
            hi = mid
    if hi < max_speed:
        hd_hi = demand(hi)
    return StationKeepingLimit(lo, f"at {hi:.4g} m/s " + _holdable(hd_hi, lim), float(heading), hd_hi)


def best_heading_limit(vehicle, attack: float, sideslip: float, *, n_headings: int = 72,
                       **kwargs) -> StationKeepingLimit:
    """`station_keeping_limit` at the heading (of ``n_headings`` evenly spaced) that holds the
    fastest current: a vehicle free to turn into the current holds more than at a fixed heading."""
    best = None
    for psi in np.linspace(0.0, 2 * np.pi, int(n_headings), endpoint=False):
        r = station_keeping_limit(vehicle, attack, sideslip, heading=float(psi), **kwargs)
        if best is None or r.speed > best.speed + 1e-12:
            best = r
    return best
