"""The controller parameters of the paper studies: the papers' structures on any vehicle, and the
RRC ROV II study's own values on the vehicle the papers describe.

`rovlab reproduce --vehicle FILE` runs both papers' studies on any vehicle.  What each study
takes from the papers is the *structure* of its controllers, which holds for any vehicle
(`PAPER_STRUCTURE`): paper 001's "PD only" has no integral action, its LQG/LTR none either,
paper 000's fuzzy controller is a fuzzy PD (whence its ~50 % steady-state error), its sliding
mode controller uses the plain boundary-layer surface.  Everything else follows the families'
design rules (`rovlab.control.tuning`) for the vehicle at hand.

On the vehicle the papers describe, the shipped RRC ROV II (recognised by its file's content,
`is_paper_vehicle`), the studies use `RRC_VALUES` instead: the gains rovlab's reproduction has
used since the controller suite was built (the papers' own gains are lost except paper 001's
outer PD, Kp = Kd = 50, whose departure is explained in the README), so that the reproduced
numbers do not move when the library's rules change.  Each study's scaling frequency has one
home: `PAPER001_OMEGA0` = 2 rad/s (paper 001 sec 5) and `PAPER000_OMEGA0` = 10 rad/s (paper
000: "the scaling frequency at 10 rad/s is chosen"), used by every design of that study.
"""

from __future__ import annotations

import hashlib
import math
from functools import lru_cache

#: paper 001's Edmunds scaling frequency (sec 5, Figs 12-14), used by all its designs (rad/s)
PAPER001_OMEGA0 = 2.0
#: paper 000's scaling frequency (section "Block diagonal dominance model"), used by all its designs
PAPER000_OMEGA0 = 10.0

#: the papers' controller structures, applied on every vehicle
PAPER_STRUCTURE = {
    "pd": {"Ki": 0.0},                 # paper 001 Table 2: "PD only"
    "pd-lqg-ltr": {"integral": False},  # paper 001's LQG/LTR baseline
    "fuzzy": {"Ki": 0.0},              # paper 000: a fuzzy PD, ~50 % steady-state error
    "smc": {"integral": False},        # paper 000: SMC with a boundary layer
}

_INF = math.inf
#: the outer PD of the RRC ROV II cascades: paper 001 prints Kp = Kd = 50, but with v_cmd in m/s
#: (rad/s) those gains need an inner loop slower than dt (1 + Kd) / 2 = 0.26 s and drive the
#: saturated H-infinity loop into a limit cycle, so the cascades share this slower outer loop
#: (first order, time constant (1 + Kd) / Kp = 3 s with a perfect inner loop)
_RRC_OUTER = {"Kp": 1.0, "Kd": 2.0, "vmax": _INF, "reference_model": False}
_RRC_MPC = {"p": 2.0, "N": 4, "Tp": 3.0, "alpha": 0.0, "beta": 0.0, "R": 1.0,
            # paper 000's rate bound is lost; a first-order thruster with tau = 0.2 s reaches 70 N
            # from rest at up to 350 N/s, and 200 N/s keeps the demand inside that
            "rate_limit": 200.0, "blocks": [2, 2]}

#: the RRC ROV II study's values (per controlled DOF x, y, z, psi), by controller
RRC_VALUES = {
    "pd": {"Kp": [150.0, 150.0, 150.0, 60.0], "Kd": [250.0, 400.0, 400.0, 40.0], "Ki": 0.0,
           "frame": "ned", "reference_model": False},
    "pid": {"Kp": [150.0, 150.0, 150.0, 60.0], "Ki": [15.0, 15.0, 15.0, 6.0], "Kd": [250.0, 400.0, 400.0, 40.0],
            "umin": -140.0, "umax": 140.0, "reference_model": False},
    "p-pi": {"Kp_pos": 0.6, "Kp_vel": [300.0, 500.0, 500.0, 50.0], "Ki_vel": [100.0, 150.0, 150.0, 15.0],
             "umin": -140.0, "umax": 140.0, "vmax": _INF, "reference_model": False},
    "smc": {"lam": 0.6, "K": [60.0, 60.0, 60.0, 15.0], "phi": 0.2, "umax": 140.0, "integral": False,
            "reference_model": False},
    "fuzzy": {"Ke": 1.0, "Kde": 2.0, "Ku": [100.0, 100.0, 100.0, 20.0], "Ki": 0.0, "reference_model": False},
    "pd-lqg-ltr": {"rho": 1e4, "integral": False, "blocks": [2, 2], **_RRC_OUTER},
    "pd-hinf": {"bandwidth": 1.0, "w2_crossover": 10.0, "wdelta_corner": 10.0, "order": 20,
                "gamma_backoff": 0.05, "weights": "textbook", "blocks": [2, 2], **_RRC_OUTER},
    "mpc": {**_RRC_MPC, **_RRC_OUTER},
    "mpc-centralized": {**_RRC_MPC, **_RRC_OUTER},
    "mpc-velocity": dict(_RRC_MPC),
}


@lru_cache(maxsize=1)
def _paper_vehicle_sha() -> str:
    from rovlab.vehicles.spec import shipped_vehicle_path

    return hashlib.sha256(shipped_vehicle_path("rrc_rov2").read_text(encoding="utf-8").encode()).hexdigest()


def is_paper_vehicle(vehicle) -> bool:
    """True for the RRC ROV II as shipped (the file the papers' numbers belong to), or another
    reading of its reconstructed values (`rovlab.model.vehicle.Vehicle.with_fields`)."""
    sha = _paper_vehicle_sha()
    return sha in (getattr(vehicle, "sha256", "") or None, getattr(vehicle, "reading_of", "") or None)


def study_parameters(vehicle, name: str, omega0: float | None = None, **extra) -> dict:
    """The parameters a paper study designs controller ``name`` with on ``vehicle``.

    The RRC ROV II study's values on the papers' vehicle, the papers' structure and the rules
    elsewhere; ``omega0`` (the study's scaling frequency) for the scaled families; ``extra``
    overrides (a sweep's varied value).
    """
    from rovlab.presets import PRESETS

    if is_paper_vehicle(vehicle):
        p = dict(RRC_VALUES.get(name, {}))
    else:
        p = dict(PAPER_STRUCTURE.get(name, {}))
    if omega0 is not None and PRESETS[name].scaled:
        p["omega0"] = float(omega0)
    p.update(extra)
    return p



def coupling_analysis(vehicle, omega0: float, omega=None):
    """The papers' coupling analysis of ``vehicle`` at ``omega0``: ``(analysis, plant_why)``.

    The papers analyse the tau_c plant (six commanded generalised forces to the six body
    velocities, two blocks of three).  That plant is rank deficient on a vehicle whose thrusters
    span fewer DOFs; the RRC ROV II's (rank 4) still pairs every output with an input, so Edmunds
    scaling exists and the papers' analysis applies.  When a row or column of tau_c is zero (a DOF
    the thrusters cannot reach at all, as on a three- or four-thruster frame), no pairing exists,
    and the question the analysis answers, how the controlled channels interact, belongs to the
    actuated plant: the controlled DOFs' commanded forces to their velocities, in two blocks of
    half the channels.
    """
    from rovlab.coupling.analysis import analyze_vehicle

    an = analyze_vehicle(vehicle, plant="tau_c", omega0=omega0, omega=omega, blocks=(3, 3))
    why = "the papers' tau_c plant (commanded generalised forces to body velocities)"
    if "edmunds" in an.scalings:
        return an, why
    n = vehicle.channels.n
    an = analyze_vehicle(vehicle, plant="actuated", omega0=omega0, omega=omega, blocks=(n // 2, n - n // 2))
    return an, (f"the actuated plant (commanded forces of the {n} controlled DOFs {vehicle.channels} "
                "to their velocities): the papers' six-channel tau_c plant has DOFs no thruster "
                "reaches, so it has no pairing to scale")
