"""The one composition root: (vehicle, controller name, parameters) -> plant, scaling and design.

Everything that turns a vehicle into a running controller goes through `design_controller`: the
CLI (`rovlab simulate --controller NAME --set P=V`), the sweep engine, the paper studies and the
benches.  It builds the vehicle's velocity plant once (`rovlab.linear.plants.velocity_plant`, one
per vehicle and plant kind), the design scaling once when the family needs one
(`rovlab.coupling.analysis.scale_plant`: Edmunds at ``omega0`` with the blocks its partition search
finds), and hands the (scaled) plant to the family's design (`rovlab.control`), whose
parameters left unset follow its documented rule (`rovlab.control.tuning`).  Nothing below this
module linearises a vehicle or scales a plant.

Controllers (`CONTROLLERS`):

================  =========================================================================
pd                Fossen's PD station keeping with integral action (Ki = 0: paper 001's PD)
pid               per-channel PID on the body-frame errors
p-pi              P on position, PI on velocity (paper 000's P-PI cascade)
smc               sliding mode with a boundary layer and an integral surface
fuzzy             Mamdani fuzzy PD (+ integral; Ki = 0: paper 000's fuzzy PD)
pd-lqg-ltr        outer PD, LQG/LTR velocity loop on the Edmunds-scaled tau_c plant (paper 001)
pd-hinf           outer PD, H-infinity mixed-sensitivity velocity loop (paper 001)
mpc               outer PD, decentralized Laguerre MPC per Edmunds block (paper 000)
mpc-centralized   outer PD, one Laguerre MPC for all channels
mpc-velocity      the decentralized MPC as a velocity controller, no position loop (paper 000)
================  =========================================================================
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from rovlab.errors import InputError

__all__ = ["CONTROLLERS", "VELOCITY_CONTROLLERS", "PRESETS", "Param", "Preset", "VehicleDesign",
           "design_controller", "parameter_names", "check_parameters", "plant_for"]


@dataclass(frozen=True)
class Param:
    """One settable design parameter of a preset.

    kind: "channels" (a number, or one per controlled DOF), "number", "int", "bool",
    "choice" (one of ``choices``), "order" (an int or "hsv"), "blocks" (sizes or "auto").
    target: the design's ``set_params`` key, or ``scaling.omega0`` / ``scaling.blocks``, or
    ``inner__weight_options.bandwidth`` (a key inside a dict parameter).
    low, strict: the range the family's design accepts (``>= low``, or ``> low`` when strict;
    None: any number), the same bound its design checks, so `check_parameters` refuses a value
    before anything is designed (a sweep checks every case's values when it is read).
    inf: whether an infinite value means something (no limit: ``vmax``, ``umax``, ...).
    """

    name: str
    kind: str
    target: str
    doc: str
    choices: tuple = ()
    low: float | None = None
    strict: bool = False
    inf: bool = False

    def bounds_text(self) -> str:
        """The range in words (``>= 0``, ``> 0 or inf``), "" without one."""
        if self.low is None:
            return "any number" + (" or +-inf" if self.inf else "")
        return f"{'>' if self.strict else '>='} {self.low:g}" + (" (inf: no limit)" if self.inf else "")


def _gain(name, target, doc, kind="channels"):
    """A gain: >= 0 (every family refuses a negative one)."""
    return Param(name, kind, target, doc, low=0.0)


def _pos(name, target, doc, kind="channels", inf=False):
    """A quantity that must be > 0 (a bandwidth, a boundary layer, a limit)."""
    return Param(name, kind, target, doc, low=0.0, strict=True, inf=inf)


def _limit(name, target, doc):
    """A force limit (umin, umax): any number, infinite for none."""
    return Param(name, "channels", target, doc, inf=True)


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    loop: str                      # "position" | "velocity"
    inputs: str                    # plant inputs: "auto" | "tau_c"
    thruster_states: bool          # thrust lags as plant states (when the thrusters have them)
    scaled: bool                   # Edmunds scaling of the plant before the design
    params: tuple
    make: Callable = field(repr=False, default=None)   # dt -> a fresh design, every parameter unset

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise InputError(f"controller {self.name!r}: unknown parameter {name!r} "
                         f"(parameters: {', '.join(p.name for p in self.params)})")


def _pd(dt):
    from rovlab.control.pd import PDStationKeepingDesign

    return PDStationKeepingDesign(dt=dt)


def _pid(dt):
    from rovlab.control.pid import PIDDesign

    return PIDDesign(dt=dt, measurement_rate=True)


def _ppi(dt):
    from rovlab.control.cascade import PPICascadeDesign

    return PPICascadeDesign(dt=dt)


def _smc(dt):
    from rovlab.control.sliding_mode import SlidingModeDesign

    return SlidingModeDesign(dt=dt, measurement_rate=True)


def _fuzzy(dt):
    from rovlab.control.fuzzy import FuzzyPDDesign

    return FuzzyPDDesign(dt=dt, measurement_rate=True)


def _outer(inner, dt):
    from rovlab.control.cascade import PDOuterCascade

    return PDOuterCascade(inner=inner, dt=dt, measurement_rate=True)


def _lqg(dt):
    from rovlab.control.lqg_ltr import LQGLTRDesign

    return _outer(LQGLTRDesign(dt=dt), dt)


def _hinf(dt):
    from rovlab.control.hinf import HinfMixedSensitivityDesign

    return _outer(HinfMixedSensitivityDesign(dt=dt), dt)


def _mpc_inner(dt, mode):
    from rovlab.control.mpc.decentralized import DecentralizedMPCDesign

    return DecentralizedMPCDesign(mode=mode, dt=dt)


def _mpc(dt):
    return _outer(_mpc_inner(dt, "decentralized"), dt)


def _mpc_central(dt):
    return _outer(_mpc_inner(dt, "centralized"), dt)


def _mpc_velocity(dt):
    from rovlab.control.velocity_loop import VelocityLoopDesign

    return VelocityLoopDesign(inner=_mpc_inner(dt, "decentralized"), dt=dt, name="mpc-velocity")


_REF = (Param("reference_model", "bool", "reference_model",
              "track the set point through the rule's velocity- and acceleration-limited reference model"),)
_OUTER = (_gain("Kp", "Kp", "outer position gain (1/s)"),
          _gain("Kd", "Kd", "outer derivative gain on the measured rate"),
          _pos("vmax", "vmax", "limit of the velocity command (m/s, rad/s; inf: none)", inf=True)) + _REF
_SCALING = (_pos("omega0", "scaling.omega0", "Edmunds scaling frequency (rad/s)", kind="number"),
            Param("blocks", "blocks", "scaling.blocks", "Edmunds block sizes, or auto"))


def _mpc_params(prefix):
    return (_pos("p", f"{prefix}p", "Laguerre pole (1/s)", kind="number"),
            Param("N", "int", f"{prefix}N", "Laguerre terms per input", low=1.0),
            _pos("Tp", f"{prefix}Tp", "prediction horizon (s)", kind="number"),
            _gain("alpha", f"{prefix}alpha", "exponential data weighting (1/s)", kind="number"),
            _gain("beta", f"{prefix}beta", "prescribed degree of stability (1/s)", kind="number"),
            _pos("R", f"{prefix}R", "weight on the control rate", kind="number"),
            _pos("rate_limit", f"{prefix}rate_limit",
                 "bound on the rate of each plant input (N/s or N m/s; inf: none)", inf=True))


PRESETS = {p.name: p for p in (
    Preset("pd", "Fossen PD station keeping with integral action (Fossen 2021 eq 12.54-12.56)", "position",
           "auto", False, False,
           (_gain("Kp", "Kp", "stiffness per DOF (N/m, N m/rad)"),
            _gain("Kd", "Kd", "damping per DOF (N s/m, N m s/rad)"),
            _gain("Ki", "Ki", "integral gain per DOF (0: PD only)"),
            Param("integral", "bool", "integral", "integral action in the default rule"),
            _pos("zone", "zone", "integration zone (m, rad; inf: everywhere)", inf=True),
            _pos("I_max", "I_max", "clamp of the integral term (N, N m; inf: none)", inf=True),
            Param("frame", "choice", "frame", "frame of the gains", ("ned", "body"))) + _REF, _pd),
    Preset("pid", "per-channel PID on the body-frame errors", "position", "auto", False, False,
           (_gain("Kp", "Kp", "proportional gain"), _gain("Ki", "Ki", "integral gain"),
            _gain("Kd", "Kd", "derivative gain"), _pos("N", "N", "derivative filter N", kind="number"),
            _limit("umin", "umin", "lower force limit"),
            _limit("umax", "umax", "upper force limit")) + _REF, _pid),
    Preset("p-pi", "P on position, PI on velocity (paper 000's P-PI cascade)", "position", "auto", False, False,
           (_gain("Kp_pos", "Kp_pos", "position gain (1/s)"),
            _gain("Kp_vel", "Kp_vel", "velocity P gain"),
            _gain("Ki_vel", "Ki_vel", "velocity I gain"),
            _pos("vmax", "vmax", "velocity command limit (inf: none)", inf=True),
            _limit("umin", "umin", "lower force limit"),
            _limit("umax", "umax", "upper force limit")) + _REF, _ppi),
    Preset("smc", "sliding mode, boundary layer, integral surface (Slotine & Li 1991)", "position", "auto",
           False, False,
           (_pos("lam", "lam", "surface bandwidth (1/s)"),
            _pos("K", "K", "switching gain"),
            _pos("phi", "phi", "boundary layer thickness"),
            _pos("umax", "umax", "force limit (inf: none)", inf=True),
            Param("integral", "bool", "integral", "integral sliding surface"),
            _gain("Kd", "Kd", "linear gain on s")) + _REF, _smc),
    Preset("fuzzy", "Mamdani fuzzy PD (+ integral)", "position", "auto", False, False,
           (_pos("Ke", "Ke", "error scaling"), _pos("Kde", "Kde", "rate scaling"),
            _pos("Ku", "Ku", "output scaling"), _gain("Ki", "Ki", "integral gain (0: PD)"),
            _pos("I_max", "I_max", "clamp of the integral term (inf: none)", inf=True),
            Param("n_sets", "int", "n_sets", "fuzzy sets per universe (odd, >= 3)", low=3.0)) + _REF, _fuzzy),
    Preset("pd-lqg-ltr", "outer PD, LQG/LTR velocity loop on the Edmunds-scaled tau_c plant (paper 001)",
           "position", "tau_c", False, True,
           _OUTER + (_gain("rho", "inner__rho", "LTR recovery gain", kind="number"),
                     Param("integral", "bool", "inner__integral", "integral action in the velocity loop")) + _SCALING,
           _lqg),
    Preset("pd-hinf", "outer PD, H-infinity mixed-sensitivity velocity loop (paper 001 sec 7)", "position",
           "auto", True, True,
           _OUTER + (_pos("bandwidth", "inner__weight_options.bandwidth",
                          "bandwidth of the performance weight (rad/s, scaled plant)", kind="number"),
                     _pos("w2_crossover", "inner__weight_options.w2_crossover",
                          "crossover of the input weight (rad/s)", kind="number"),
                     _pos("wdelta_corner", "inner__weight_options.wdelta_corner",
                          "corner of the uncertainty weight (rad/s)", kind="number"),
                     _gain("gamma_backoff", "inner__gamma_backoff", "relative gamma backoff", kind="number"),
                     Param("order", "order", "inner__order", "controller order after reduction (int or hsv)"),
                     Param("weights", "choice", "inner__weights", "weight set", ("textbook", "paper"))) + _SCALING,
           _hinf),
    Preset("mpc", "outer PD, decentralized Laguerre MPC per Edmunds block (paper 000)", "position", "auto",
           True, True, _OUTER + _mpc_params("inner__") + _SCALING, _mpc),
    Preset("mpc-centralized", "outer PD, one Laguerre MPC for all channels", "position", "auto", True, True,
           _OUTER + _mpc_params("inner__") + _SCALING, _mpc_central),
    Preset("mpc-velocity", "decentralized Laguerre MPC as a velocity controller (paper 000)", "velocity",
           "auto", True, True, _mpc_params("inner__") + _SCALING, _mpc_velocity),
)}

#: every closed-loop controller of `rovlab simulate --controller`
CONTROLLERS = tuple(PRESETS)
#: the ones that track the scenario's velocity reference nu_ref and leave the position free
VELOCITY_CONTROLLERS = tuple(k for k, p in PRESETS.items() if p.loop == "velocity")


def _preset(name: str) -> Preset:
    if name not in PRESETS:
        raise InputError(f"controller {name!r}: choose one of {', '.join(CONTROLLERS)}")
    return PRESETS[name]


def parameter_names(name: str) -> tuple:
    """The settable parameters of controller ``name``."""
    return tuple(p.name for p in _preset(name).params)


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


_INF_TEXT = {"inf": np.inf, "+inf": np.inf, "-inf": -np.inf, "infinity": np.inf, "-infinity": -np.inf}


def _inf(v):
    """``"inf"`` / ``"-inf"`` (how JSON records an infinite bound) as floats, anything else as is."""
    if isinstance(v, str) and v.strip().lower() in _INF_TEXT:
        return float(_INF_TEXT[v.strip().lower()])
    if isinstance(v, (list, tuple)):
        return [_inf(x) for x in v]
    return v


def _check_range(what: str, p: Param, value, vals) -> None:
    """``vals`` (the numbers of ``value``) within ``p``'s range (`Param.low`, `Param.inf`)."""
    for x in vals:
        x = float(x)
        if np.isinf(x) and not p.inf:
            raise InputError(f"{what} = {value!r}: needs finite numbers ({p.bounds_text()})")
        if p.low is not None and not np.isinf(x) and (x <= p.low if p.strict else x < p.low):
            each = " on every channel" if p.kind == "channels" else ""
            raise InputError(f"{what} = {value!r}: must be {p.bounds_text()}{each}")
        if p.low is not None and x == -np.inf:
            raise InputError(f"{what} = {value!r}: must be {p.bounds_text()}")


def _check_value(preset: Preset, p: Param, value, n_channels: int | None):
    what = f"controller {preset.name!r}: {p.name}"
    if p.kind in ("channels", "number"):
        value = _inf(value)
    if p.kind == "channels":
        vals = [value] if _is_number(value) else value
        if (not isinstance(vals, (list, tuple, np.ndarray)) or len(vals) == 0
                or not all(_is_number(x) and not np.isnan(x) for x in vals)):
            raise InputError(f"{what} = {value!r}: needs a number or a list of numbers, one per controlled DOF")
        if n_channels is not None and len(vals) not in (1, n_channels):
            raise InputError(f"{what} = {value!r}: {len(vals)} values for {n_channels} controlled DOFs")
        _check_range(what, p, value, vals)
        return float(vals[0]) if len(vals) == 1 and _is_number(value) else [float(x) for x in vals]
    if p.kind == "number":
        if not _is_number(value) or not np.isfinite(value):
            raise InputError(f"{what} = {value!r}: needs a finite number")
        _check_range(what, p, value, [value])
        return float(value)
    if p.kind == "int":
        if not _is_number(value) or not np.isfinite(value) or float(value) != int(value):
            raise InputError(f"{what} = {value!r}: needs a whole number")
        _check_range(what, p, value, [value])
        if p.name == "n_sets" and int(value) % 2 == 0:
            raise InputError(f"{what} = {value!r}: needs an odd number >= 3 (a middle set for zero)")
        return int(value)
    if p.kind == "bool":
        if not isinstance(value, (bool, np.bool_)):
            raise InputError(f"{what} = {value!r}: needs true or false")
        return bool(value)
    if p.kind == "choice":
        if value not in p.choices:
            raise InputError(f"{what} = {value!r}: choose one of {', '.join(p.choices)}")
        return value
    if p.kind == "order":
        if value == "hsv" or (_is_number(value) and float(value) == int(value) and value >= 1):
            return value if value == "hsv" else int(value)
        raise InputError(f"{what} = {value!r}: needs a whole number >= 1 or 'hsv'")
    if p.kind == "blocks":
        if value == "auto":
            return value
        if (isinstance(value, (list, tuple)) and value and all(_is_number(x) and float(x) == int(x) and x >= 1
                                                               for x in value)):
            return tuple(int(x) for x in value)
        raise InputError(f"{what} = {value!r}: needs 'auto' or a list of block sizes, e.g. [2, 2]")
    raise AssertionError(p.kind)


def check_parameters(name: str, params: dict | None, n_channels: int | None = None) -> dict:
    """``params`` validated against controller ``name``'s parameters (names and kinds).

    Raises
    ------
    InputError
        An unknown name (the message lists the valid ones), a value of the wrong kind, or one
        outside the range the family's design accepts (`Param.low`: a negative gain, a
        bandwidth <= 0, an infinite gain; umin >= umax).
    """
    preset = _preset(name)
    out = {}
    for k, v in (params or {}).items():
        out[k] = _check_value(preset, preset.param(k), v, n_channels)
    if "umin" in out and "umax" in out:
        lo, hi = np.broadcast_arrays(np.asarray(out["umin"], float), np.asarray(out["umax"], float))
        if np.any(lo >= hi):
            raise InputError(f"controller {name!r}: umin = {params['umin']!r} and umax = {params['umax']!r}: "
                             "umin must be < umax on every channel")
    return out


# ------------------------------------------------------------------------------ plants, once
_PLANTS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def plant_for(vehicle, inputs: str = "auto", thruster_states: bool = True, attitude: str = "angle"):
    """The velocity plant of ``vehicle`` (built once per vehicle and kind, then reused).

    The cascades' inner loops regulate a controlled roll or pitch by its angle
    (``attitude="angle"``, `rovlab.linear.plants`)."""
    from rovlab.linear.plants import velocity_plant

    cache = _PLANTS.setdefault(vehicle, {})
    key = (inputs, bool(thruster_states), attitude)
    if key not in cache:
        cache[key] = velocity_plant(vehicle, inputs=inputs, thruster_states=thruster_states, attitude=attitude)
    return cache[key]


@dataclass
class VehicleDesign:
    """What `design_controller` built: the design (with its results), the plant it was designed
    on (scaled if the family scales), the scaling, and the controller to simulate."""

    name: str
    design: object
    plant: object
    scaling: object
    omega0: float | None
    given: dict

    @property
    def controller(self):
        return self.design.controller_

    def parameters(self) -> dict:
        """The design parameters actually used, by preset name (the rule's values where none was
        given), as plain JSON-ready values."""
        d = self.design
        out = {}
        for part in (d, getattr(d, "inner", None)):
            pp = getattr(part, "params_", None) if part is not None else None
            for k, v in (pp or {}).items():
                if k in ("M", "D"):
                    continue
                out.setdefault(k, _plain(v))
        if self.scaling is not None:
            out["omega0"] = self.omega0
            out["blocks"] = [list(map(int, b)) for b in (self.scaling.blocks or ())]
            outs, ins = self.scaling.scaled_labels()
            out["pairs"] = [f"{o}<-{i}" for o, i in zip(outs, ins)]
        return out

    def to_dict(self) -> dict:
        return {"controller": self.name, "plant": self.plant.physical().to_dict(),
                "given": {k: _plain(v) for k, v in self.given.items()}, "parameters": self.parameters()}


def _plain(v):
    if isinstance(v, np.ndarray):
        return [None if not np.isfinite(x) else float(x) for x in v.ravel()] if v.dtype.kind == "f" else v.tolist()
    if isinstance(v, (np.floating, float)):
        return float(v) if np.isfinite(v) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def _apply(design, target: str, value) -> None:
    """Set ``target``: a set_params key, or ``key.entry`` for one entry of a dict parameter
    (``inner__weight_options.bandwidth``)."""
    path, _, entry = target.partition(".")
    if entry:
        obj = design
        parts = path.split("__")
        for part in parts[:-1]:
            obj = getattr(obj, part)
        d = dict(getattr(obj, parts[-1]) or {})
        d[entry] = value
        setattr(obj, parts[-1], d)
        return
    design.set_params(**{path: value})


def design_controller(vehicle, name: str, *, params: dict | None = None, dt: float = 0.01) -> VehicleDesign:
    """Design controller ``name`` for ``vehicle`` at controller sample time ``dt`` (s).

    Parameters
    ----------
    vehicle : rovlab.model.vehicle.Vehicle
    name : one of `CONTROLLERS`
    params : {parameter: value} (`parameter_names`); everything not given follows the family's
        rule (`rovlab.control.tuning`)
    dt : controller sample time (s)

    Returns
    -------
    VehicleDesign, its ``controller`` ready for `rovlab.sim.simulate.simulate`.

    Raises
    ------
    InputError
        Unknown controller or parameter, a value of the wrong kind.
    DesignError
        A design condition that fails for this vehicle (named by the family).
    """
    preset = _preset(name)
    if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
        raise InputError(f"design_controller: dt = {dt!r} must be a positive sample time (s)")
    given = check_parameters(name, params, vehicle.channels.n)
    plant = plant_for(vehicle, preset.inputs, preset.thruster_states)
    scaling, omega0 = None, None
    if preset.scaled:
        from rovlab.control.tuning import bandwidths
        from rovlab.coupling.analysis import scale_plant

        omega0 = given.get("omega0")
        if omega0 is None:
            # the scaling frequency of the rule: the velocity loop's bandwidth (the slowest
            # channel's), where the decoupling the scaling buys matters most
            omega0 = float(np.min(bandwidths(plant, dt).velocity))
        scaling = scale_plant(plant, omega0=omega0, blocks=given.get("blocks", "auto"))
        plant = plant.scaled(scaling)
    design = preset.make(dt)
    for k, v in given.items():
        p = preset.param(k)
        if p.target.startswith("scaling."):
            continue
        if p.name == "rate_limit":
            lim = np.abs(np.asarray(v, float))
            design.inner.dumin, design.inner.dumax = -lim, lim
            continue
        _apply(design, p.target, v)
    design.design(plant)
    return VehicleDesign(name, design, plant, scaling, omega0, given)
