"""The registry of the values the two papers lost or left open, and the headline results each can move.

rovlab reproduces paper 001 (Chin, Lau, Low, Seet: the RRC ROV II's model and cascaded
H-infinity control) and paper 000 (Chin et al.: decentralized MPC of the RRC ROV with design
scaling) on the shipped vehicle file ``rrc_rov2.toml``.  About twenty of the values the
reproduction rests on were not printed, or were printed so that more than one reading fits: the
vehicle file marks them *reconstructed* or *assumed* in its ``[provenance]``; the studies' own
choices (controller weights and gains, the Table 1 and Table 2 runs) are documented in the README
("Reproduction notes") and `rovlab.studies.parameters`.  Each is a `Reconstructed` entry here:
its nominal value (what the reproduction uses), its plausible range or discrete readings with the
reason for them (the paper place or the physics), the provenance text, and the dependency map:
the headline results (`HEADLINES`) whose computation reads the value.  Only those are evaluated
when the value moves (`rovlab.studies.sensitivity`), so a value the model reads nowhere (the DC
motor's constants: every headline run uses eq 39's first-order thruster) costs nothing.

Three kinds of value (``kind``):

* ``"vehicle"``: fields of the vehicle file, by their dotted paths (thrusters by name); a reading
  is `rovlab.model.vehicle.Vehicle.with_fields` of the changes `Reconstructed.changes` gives, and
  a reading of the papers' vehicle keeps the RRC ROV II study's values
  (`rovlab.studies.parameters.is_paper_vehicle`).
* ``"design"``: controller parameters of the RRC ROV II study (`rovlab.studies.parameters.
  RRC_VALUES`), ``controller.parameter``; ``scale`` entries multiply the study's values.
* ``"scenario"``: a field of one of the studies' runs (``table1.current_speed``,
  ``table2.drift``, ...).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

__all__ = ["Reconstructed", "Headline", "HEADLINES", "EVALUATIONS", "registry", "provenance_of",
           "field_value", "MODEL_HEADLINES"]


@dataclass(frozen=True)
class Headline:
    """A headline result of the reproduction.

    Attributes
    ----------
    key : str
    title : str
    evaluation : str
        The computation that yields it (one of `EVALUATIONS`); headlines sharing one are computed
        together.
    source : str
        Where the paper states it.
    claim : str
        What the paper claims (or what rovlab found where the paper's values are lost).
    """

    key: str
    title: str
    evaluation: str
    source: str
    claim: str


HEADLINES = {h.key: h for h in (
    Headline("added_mass", "Added mass by strip theory", "strip_theory",
             "paper 001 sec 3.2 a, eq 18, Table 1",
             "strip theory over Table 1's cylinders gives the printed added mass"),
    Headline("edmunds_001", "Edmunds pairing and blocks at 2 rad/s", "coupling",
             "paper 001 sec 5, Fig. 13", "outputs p v q | u r w, two 3 x 3 blocks"),
    Headline("edmunds_000", "Edmunds pairing and blocks at 10 rad/s", "coupling",
             'paper 000 sec "Block diagonal dominance model"', "outputs u q w | r v p (surge, pitch, heave | yaw, sway, roll)"),
    Headline("dominance_000", "Dominance two-norms after each scaling", "coupling",
             'paper 000 sec "Block diagonal dominance model"',
             "row / column two-norms: unscaled 4.9e3 / 3.3e3, Perron-Frobenius 159 / 334, Edmunds = one-norm 323 / 497"),
    Headline("hinf", "H-infinity gamma and controller order", "hinf",
             "paper 001 sec 7, Fig. 16", "a stabilising mixed-sensitivity controller, order 54 reduced to 20"),
    Headline("table1_two_norm", "Table 1 ranking by the two-norm", "table1",
             "paper 000 Table 1", "MPC (Edmunds) lowest two-norm of the velocity response"),
    Headline("table1_inf_norm", "Table 1 ranking by the infinity norm", "table1",
             "paper 000 Table 1", "MPC (Edmunds) lowest infinity norm of the velocity response"),
    Headline("table2", "Table 2 ranking by position spread", "table2",
             "paper 001 sec 8, Table 2", "PD-H-infinity the smallest spread of position"),
    Headline("stability_limit", "Current speed of the robust-stability limit", "current_limits",
             "paper 000 Fig. 14", "robustly stable up to about 3 m/s of current"),
    Headline("station_keeping_limit", "Current speed up to which the vehicle holds station", "current_limits",
             "paper 000 Fig. 14 (the current sweep's premise)", "station keeping in currents up to about 3 m/s"),
    Headline("gain_sweep", "MPC sensitivity to its parameters (gain sweeps)", "gain_sweep",
             "paper 000 Figs 19-22 and conclusion", "the MPC is quite sensitive to some control parameters"),
)}

#: the computations behind the headlines, cheapest first
EVALUATIONS = ("strip_theory", "coupling", "hinf", "table1", "current_limits", "table2", "gain_sweep")

#: the headlines computed on the vehicle's dynamic model (everything but the strip-theory sum)
MODEL_HEADLINES = tuple(k for k in HEADLINES if k != "added_mass")
#: the tau_c plant of the coupling analysis has no thruster lags (`rovlab.coupling.analysis.
#: plant_model`) and the station-keeping limit is a steady state (`rovlab.sim.holding`): the
#: thruster time constant reaches every other model headline
_LAGGED = tuple(k for k in MODEL_HEADLINES
                if k not in ("edmunds_001", "edmunds_000", "dominance_000", "station_keeping_limit"))
_TABLE1 = ("table1_two_norm", "table1_inf_norm")
#: the MPC's parameters reach the robust-stability limit (its loop), not the station-keeping one
#: (what the thrusters can hold, whatever the controller: `rovlab.studies.robust.current_limits`)
_MPC = _TABLE1 + ("stability_limit", "gain_sweep")


@dataclass(frozen=True)
class Reconstructed:
    """One value the papers lost or left open, and how far it may move.

    Attributes
    ----------
    name : str
        Short identifier (case files, tables).
    label : str
        What it is, in words.
    kind : {"vehicle", "design", "scenario"}
    target : tuple of str
        Vehicle: the dotted paths of the vehicle file it sets (``"thrusters.T3.position.2"``);
        design: ``"controller.parameter"`` paths; scenario: ``"run.field"``.
    nominal : object
        The value the reproduction uses (for vehicle fields, the shipped file's).
    low, high : object or None
        The ends of the plausible range (None: no reading on that side).
    readings : tuple of (label, value)
        Discrete alternatives instead of (or beside) a range.
    reason : str
        Why the range: the paper place or the physics, one sentence.
    provenance : str
        Vehicle fields: the vehicle file's ``[provenance]`` entry; others: where the nominal
        value is documented.
    affects : tuple of str
        The `HEADLINES` whose computation reads the value (the dependency map).
    unit : str
    signs : tuple of float
        Vehicle: value ``v`` sets ``target[i]`` to ``signs[i] * v`` (a mirror-symmetric pair).
    scale : bool
        Design: the value is a factor on the study's values of the targets.
    quick : bool
        In the quick stage's subset.
    not_evaluable : dict
        Reading label -> why it cannot be evaluated (recorded, not run).
    """

    name: str
    label: str
    kind: str
    target: tuple
    nominal: object
    reason: str
    provenance: str
    affects: tuple
    low: object = None
    high: object = None
    readings: tuple = ()
    unit: str = ""
    signs: tuple = ()
    scale: bool = False
    quick: bool = False
    not_evaluable: dict = field(default_factory=dict)

    def extremes(self) -> list:
        """The readings the sensitivity study evaluates: ``[(label, value), ...]`` -- ``low`` and
        ``high`` where given, then the discrete readings (not-evaluable ones included)."""
        out = [(k, v) for k, v in (("low", self.low), ("high", self.high)) if v is not None]
        return out + [(k, v) for k, v in self.readings]

    def setting(self, label: str):
        """The value of reading ``label`` ("nominal", "low", "high" or a discrete reading)."""
        if label == "nominal":
            return self.nominal
        for k, v in self.extremes():
            if k == label:
                return v
        raise KeyError(f"{self.name}: no reading {label!r} (readings: {', '.join(k for k, _ in self.extremes())})")

    def changes(self, value) -> dict:
        """The ``{target: value}`` a reading sets: ``signs`` mirror a pair, a tuple as long as
        ``target`` gives one value per target, anything else goes to every target."""
        if self.signs:
            return {p: s * value for p, s in zip(self.target, self.signs)}
        if isinstance(value, tuple) and len(self.target) > 1 and len(value) == len(self.target):
            return {p: _list(v) for p, v in zip(self.target, value)}
        return {p: _list(value) for p in self.target}

    def shown(self, value) -> str:
        """A reading's value in words (for labels)."""
        if self.name == "tether_EA" and value is None:
            return "E pi d^2/4 = 3.08e+07"
        if self.name == "damping_form":
            lin = value[0]
            return "linear" if any(lin) else "quadratic"
        if isinstance(value, dict):
            return ", ".join(f"{k} {_num(v)}" for k, v in value.items())
        if isinstance(value, tuple) and len(value) == len(self.target) and len(self.target) > 1 and not self.signs:
            vals = {}
            for p, v in zip(self.target, value):
                vals.setdefault(p.rsplit(".", 1)[-1], v)
            return ", ".join(f"{k} {_num(v)}" for k, v in vals.items())
        if isinstance(value, (tuple, list)):
            return "(" + ", ".join(_num(v) for v in value) + ")"
        if self.scale:
            return f"x{_num(value)}"
        return _num(value)

    def to_dict(self) -> dict:
        """JSON-ready: everything but the changes' mechanics."""
        def plain(v):
            return json.loads(json.dumps(v, default=str))

        return {"label": self.label, "kind": self.kind, "target": list(self.target), "unit": self.unit,
                "nominal": plain(self.nominal), "nominal_shown": self.shown(self.nominal),
                "low": plain(self.low), "high": plain(self.high),
                "readings": {k: plain(v) for k, v in self.readings},
                "shown": {k: self.shown(v) for k, v in self.extremes()},
                "scale": self.scale, "reason": self.reason, "provenance": self.provenance,
                "affects": list(self.affects), "not_evaluable": dict(self.not_evaluable),
                "quick": self.quick}


def _num(v) -> str:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return str(v)
    return f"{v:.4g}"


# ------------------------------------------------------------------------------ vehicle file
def _index_path(spec, dotted: str) -> str:
    """``dotted`` with list entries named by ``name`` turned into their indices."""
    data = spec.model_dump(mode="python")
    cur, out = data, []
    for part in dotted.split("."):
        if isinstance(cur, list):
            if part.isdigit():
                idx = int(part)
            else:
                idx = next(i for i, e in enumerate(cur) if isinstance(e, dict) and e.get("name") == part)
            out.append(str(idx))
            cur = cur[idx]
        else:
            out.append(part)
            cur = cur[part] if isinstance(cur, dict) else None
    return ".".join(out)


def field_value(spec, dotted: str):
    """The vehicle file's value at ``dotted`` (the paths of `Vehicle.with_fields`)."""
    cur = spec.model_dump(mode="python")
    for part in _index_path(spec, dotted).split("."):
        cur = cur[int(part)] if isinstance(cur, list) else cur[part]
    return cur


def provenance_of(spec, dotted: str, key: str | None = None) -> str:
    """The ``[provenance]`` entry that covers ``dotted``: the given ``key``, or the longest
    provenance path that is a prefix of the field's (``thrusters`` covers ``thrusters.0.position``)."""
    prov = spec.provenance
    if key is not None:
        return prov.get(key, "")
    path = _index_path(spec, dotted)
    best = ""
    for k in prov:
        if (path == k or path.startswith(k + ".")) and len(k) > len(best):
            best = k
    return prov[best] if best else ""


def _list(v):
    """Tuples as lists: the vehicle schema is strict about TOML's arrays."""
    return [_list(x) for x in v] if isinstance(v, (tuple, list)) else v


def _tuple(v):
    return tuple(_tuple(x) for x in v) if isinstance(v, list) else v


# ------------------------------------------------------------------------------ the registry
def registry(vehicle=None) -> tuple:
    """The reconstructed values of the RRC ROV II reproduction (module docstring).

    Parameters
    ----------
    vehicle : Vehicle, optional
        The papers' vehicle (default: the shipped RRC ROV II); its file gives the vehicle
        entries' nominal values and provenance.

    Returns
    -------
    tuple of Reconstructed
    """
    from rovlab.studies import paper001
    from rovlab.studies.parameters import RRC_VALUES

    if vehicle is None:
        from rovlab.model.vehicle import Vehicle

        vehicle = Vehicle.from_file()
    spec = vehicle.spec

    def val(path):
        return _tuple(field_value(spec, path))

    def prov(path, key=None):
        text = provenance_of(spec, path, key)
        return text or "none in the vehicle file's [provenance] (README \"Reproduction notes\")"

    lin = val("damping.linear")
    quad = val("damping.quadratic")
    t = spec.tether
    area = math.pi * t.diameter ** 2 / 4.0
    g = spec.environment.gravity
    in_air = t.density * g * area
    wet = in_air - spec.environment.water_density * g * area
    ea_default = t.youngs_modulus * area
    table2_vals = RRC_VALUES["pd-hinf"]
    mpc = RRC_VALUES["mpc-velocity"]
    outer = (RRC_VALUES["pd-hinf"]["Kp"], RRC_VALUES["pd-hinf"]["Kd"])
    outer_targets = tuple(f"{c}.{p}" for c in ("pd-hinf", "pd-lqg-ltr", "mpc") for p in ("Kp", "Kd"))

    def outer_reading(kp, kd):
        return (kp, kd) * 3

    mpc_both = ("mpc", "mpc-velocity")
    study = "rovlab.studies.parameters.RRC_VALUES (README \"Reproduction notes\")"
    entries = [
        # ---------------------------------------------------------------- vehicle: damping
        Reconstructed(
            "damping_form", "drag-test coefficients as linear or quadratic damping", "vehicle",
            ("damping.linear", "damping.quadratic"), (lin, quad),
            readings=(("quadratic", (tuple(0.0 for _ in lin), lin)),),
            reason=("paper 001 sec 3.2 c prints the drag-test coefficients in N s^2/m^2 (quadratic units) but "
                    "eq 21, 45 and 50 use them as the linear damping; read as quadratic, the hover "
                    "linearisation has no velocity damping at all"),
            provenance=prov("damping.linear") + "; " + prov("damping.quadratic"),
            affects=MODEL_HEADLINES, quick=True),
        # ---------------------------------------------------------------- vehicle: thruster layout
        Reconstructed(
            "T12_lateral", "T1/T2 lateral lever arm", "vehicle",
            ("thrusters.T1.position.1", "thrusters.T2.position.1"), abs(val("thrusters.T1.position.1")),
            low=0.293, high=0.36, signs=(-1.0, 1.0), unit="m",
            reason=("paper 001 eq 8 lost which surviving number (0.293, 0.31, 0.017, 0.016 m) is which arm: "
                    "0.293 m swaps the two lateral arms; 0.36 m puts T1/T2 on the floats' line, the widest the "
                    "0.9 m frame leaves for a 0.09 m thruster"),
            provenance=prov("thrusters.T1.position.1"), affects=MODEL_HEADLINES),
        Reconstructed(
            "T12_height", "T1/T2 height below the CG", "vehicle",
            ("thrusters.T1.position.2", "thrusters.T2.position.2"), val("thrusters.T1.position.2"),
            low=-val("thrusters.T1.position.2"), unit="m",
            reason=("paper 001 eq 8 lost its symbols and with them the sign: 0.017 m could be above the CG "
                    "as well as below (z down)"),
            provenance=prov("thrusters.T1.position.2"), affects=MODEL_HEADLINES),
        Reconstructed(
            "T34_lateral", "T3/T4 lateral lever arm", "vehicle",
            ("thrusters.T3.position.1", "thrusters.T4.position.1"), abs(val("thrusters.T3.position.1")),
            low=0.25, high=0.31, signs=(-1.0, 1.0), unit="m",
            reason=("paper 001 eq 8: 0.31 m swaps the lateral arms of the two pairs; 0.25 m brings the V "
                    "pair in to the barrels (y = +/-0.22 m) plus half a thruster"),
            provenance=prov("thrusters.T3.position.1"), affects=MODEL_HEADLINES),
        Reconstructed(
            "T34_forward", "T3/T4 offset forward of the CG", "vehicle",
            ("thrusters.T3.position.0", "thrusters.T4.position.0"), val("thrusters.T3.position.0"),
            low=-val("thrusters.T3.position.0"), unit="m",
            reason="paper 001 eq 8 lost the sign with the symbols: 0.016 m aft of the CG instead of forward",
            provenance=prov("thrusters.T3.position.0"), affects=MODEL_HEADLINES),
        Reconstructed(
            "T34_height", "T3/T4 height (z, down)", "vehicle",
            ("thrusters.T3.position.2", "thrusters.T4.position.2"), val("thrusters.T3.position.2"),
            low=-0.1, high=0.1, unit="m", quick=True,
            reason=("not printed at all (paper 001 eq 8 keeps four lever-arm numbers, all used elsewhere): "
                    "z = 0 puts the V pair at the CG's height; +/-0.1 m keeps it between the floats "
                    "(z = -0.3 m) and the barrels (z = +0.2 m)"),
            provenance=prov("thrusters.T3.position.2"), affects=MODEL_HEADLINES),
        # ---------------------------------------------------------------- vehicle: mass
        Reconstructed(
            "inertia_products", "sign convention of the products of inertia", "vehicle",
            ("rigid_body.inertia.products",), val("rigid_body.inertia.products"),
            readings=(("tensor", "tensor"),),
            reason=("paper 001 eq 11's sign convention was lost: 'tensor' reads the printed Ixy, Ixz, Iyz as "
                    "the tensor's entries, the opposite sign of Fossen's integral convention"),
            provenance=prov("rigid_body.inertia"), affects=MODEL_HEADLINES),
        Reconstructed(
            "X_udot", "surge added mass |X_udot|", "vehicle", ("added_mass.diagonal.0",),
            val("added_mass.diagonal.0"), high=12.0, unit="kg",
            reason=("a guess at a garbled print (paper 001 sec 3.2 a); strip theory over Table 1's cylinders "
                    "gives 12.0 kg (9.66 kg by eq 18a as printed)"),
            provenance=prov("added_mass.diagonal"), affects=MODEL_HEADLINES),
        Reconstructed(
            "N_rdot", "yaw added mass |N_rdot|", "vehicle", ("added_mass.diagonal.5",),
            val("added_mass.diagonal.5"), readings=(("as printed", 23.6),), unit="kg m^2",
            reason=("paper 001 sec 3.2 a prints '23.6', read as 6.23 (digit groups reversed, and strip theory "
                    "gives 6.23); taken literally it is 23.6"),
            provenance=prov("added_mass.diagonal"), affects=MODEL_HEADLINES),
        Reconstructed(
            "strip_theory_about", "point about which strip theory sums the components", "vehicle",
            ("added_mass.strip_theory_about",), val("added_mass.strip_theory_about"),
            readings=(("body_origin", "body_origin"),),
            reason=("paper 001 eq 18 sums over the components without saying about which point; about the "
                    "body origin adds each component's parallel-axis terms (its reconstructed position)"),
            provenance=prov("added_mass.components"),
            # the model uses the printed diagonal (added_mass.model = "diagonal"): only the
            # strip-theory comparison reads the components
            affects=("added_mass",), quick=True),
        Reconstructed(
            "T34_component_axis", "axis of the inclined thrusters' cylinders in strip theory", "vehicle",
            ("added_mass.components.thruster T3.axis", "added_mass.components.thruster T4.axis"),
            val("added_mass.components.thruster T3.axis"), readings=(("y", "y"),),
            reason=("paper 001 Table 1 gives sizes only; T3/T4 lie at 45 deg between y and z, which a "
                    "cylinder along x, y or z cannot hold: 'y' is the other end of that choice"),
            provenance=prov("added_mass.components"), affects=("added_mass",)),
        # ---------------------------------------------------------------- vehicle: thrusters
        Reconstructed(
            "tau_T", "thruster time constant", "vehicle", ("thruster_model.time_constant",),
            val("thruster_model.time_constant"), low=0.02, unit="s", quick=True,
            reason=("paper 001 eq 39 prints 0.2 s, which could also read 0.02 s ('transients die within "
                    "0.5 s' favours 0.2)"),
            provenance=prov("thruster_model.time_constant"), affects=_LAGGED),
        Reconstructed(
            "motor_J_m", "DC-motor rotor inertia (with K_m, R_m, K_v)", "vehicle",
            ("thruster_model.dc_motor.J_m",), val("thruster_model.dc_motor.J_m"), low=0.013, high=0.052,
            unit="kg m^2",
            reason=("not printed (paper 001 eq 29-38 name the constants only); chosen for the steady thrust "
                    "and time constant of eq 39, a factor 2 either way; no headline reads it: every headline "
                    "run uses eq 39's first-order thruster, the DC-motor model enters only Fig. 9"),
            provenance=prov("thruster_model.dc_motor.J_m"), affects=()),
        # ---------------------------------------------------------------- vehicle: tether
        Reconstructed(
            "tether_EA", "tether axial stiffness EA", "vehicle", ("tether.EA",), val("tether.EA"),
            low=3e4, unit="N",
            reason=(f"paper 001 sec 3.4 prints EA = 3e4 N, which contradicts its own E and d "
                    f"(E pi d^2/4 = {ea_default:.3g} N): either an exponent or the modulus was lost"),
            provenance=prov("tether.EA"), affects=("table2",)),
        Reconstructed(
            "rov_depth", "ROV depth on its tether", "vehicle", ("tether.rov_depth",), val("tether.rov_depth"),
            low=30.0, high=200.0, unit="m", quick=True,
            reason=("not printed in paper 001; 100 m is the 'current operating depth' of paper 000 sec 'ROV "
                    "model descriptions'; 30 m is a harbour trial, 200 m near Table 2's 'deeper' reading, where "
                    "the slack 300 m cable's ROV-end pull w (L - h) / 2 is about half the lift"),
            provenance=prov("tether.rov_depth"), affects=("table2",)),
        Reconstructed(
            "tether_weight", "tether weight per length in water", "vehicle", ("tether.weight_per_length",),
            val("tether.weight_per_length"), low=round(wet, 3), unit="N/m",
            reason=(f"paper 001 sec 3.4's W_c = 1 N/m equals the cable's weight in air ({t.density:g} kg/m^3, "
                    f"d = {t.diameter:g} m: {in_air:.3g} N/m); in sea water such a cable is buoyant, "
                    f"{wet:.3g} N/m"),
            provenance=prov("tether.weight_per_length", "tether.length"), affects=("table2",),
            not_evaluable={"low": ("a buoyant cable cannot be represented: the vehicle schema requires "
                                   "tether.weight_per_length > 0 and rovlab's catenary (paper 001 eq 40, "
                                   "rovlab.model.tether.Cable) a sinking cable; paper001.table2_readings keeps "
                                   "this reading as statics only ('cable_in_air')")}),
        # ---------------------------------------------------------------- design: H-infinity, LQG, PD
        Reconstructed(
            "hinf_bandwidth", "H-infinity performance-weight bandwidth", "design", ("pd-hinf.bandwidth",),
            table2_vals["bandwidth"], low=0.5, high=2.0, unit="rad/s", quick=True,
            reason=("paper 001 sec 7's W1 is lost (read literally it gives a degenerate problem); S&P's "
                    "textbook weight at 1 rad/s on the scaled plant, a factor 2 either way"),
            provenance=study, affects=("hinf", "table2")),
        Reconstructed(
            "hinf_w2_crossover", "H-infinity input-weight crossover", "design", ("pd-hinf.w2_crossover",),
            table2_vals["w2_crossover"], low=5.0, high=20.0, unit="rad/s",
            reason="paper 001 sec 7 names W2 but its values are lost; a factor 2 about rovlab's 10 rad/s",
            provenance=study, affects=("hinf", "table2")),
        Reconstructed(
            "hinf_wdelta_corner", "H-infinity uncertainty-weight corner", "design", ("pd-hinf.wdelta_corner",),
            table2_vals["wdelta_corner"], low=5.0, high=20.0, unit="rad/s",
            reason="paper 001 sec 7's additive uncertainty weight is not printed; a factor 2 about 10 rad/s",
            provenance=study, affects=("hinf", "table2")),
        Reconstructed(
            "lqg_rho", "LQG/LTR recovery gain", "design", ("pd-lqg-ltr.rho",), RRC_VALUES["pd-lqg-ltr"]["rho"],
            low=1e2, high=1e6,
            reason="paper 001 sec 8's LQG/LTR baseline prints no recovery gain; two decades either way",
            provenance=study, affects=("table2",)),
        Reconstructed(
            "outer_pd", "outer PD of the cascades (Kp, Kd)", "design", outer_targets, outer_reading(*outer),
            readings=(("half", outer_reading(0.5 * outer[0], 0.5 * outer[1])),
                      ("double", outer_reading(2.0 * outer[0], 2.0 * outer[1])),
                      ("printed", outer_reading(50.0, 50.0))),
            reason=("paper 001 prints Kp = Kd = 50 (sec 8), which with the velocity command in m/s drives the "
                    "saturated inner loop into a limit cycle; rovlab's Kp = 1, Kd = 2 (a 3 s position loop), "
                    "halved, doubled, and the print"),
            provenance=study, affects=("table2",) + _TABLE1),
        Reconstructed(
            "pd_gains", "PD-only gains (Table 2's baseline)", "design", ("pd.Kp", "pd.Kd"), 1.0,
            low=0.5, high=2.0, scale=True,
            reason="paper 001's PD-only gains are not printed; rovlab's, a factor 2 either way",
            provenance=study, affects=("table2",)),
        # ---------------------------------------------------------------- design: MPC
        Reconstructed(
            "mpc_p", "MPC Laguerre pole p", "design", tuple(f"{c}.p" for c in mpc_both), mpc["p"],
            low=1.0, high=4.0, unit="1/s",
            reason="paper 000's MPC parameters are lost; its gain sweeps (Figs 19-22) span p = 1..4",
            provenance=study, affects=_MPC),
        Reconstructed(
            "mpc_N", "MPC Laguerre terms N", "design", tuple(f"{c}.N" for c in mpc_both), mpc["N"],
            low=2, high=8, reason="paper 000's MPC parameters are lost; its gain sweeps span N = 2..8",
            provenance=study, affects=_MPC),
        Reconstructed(
            "mpc_Tp", "MPC prediction horizon Tp", "design", tuple(f"{c}.Tp" for c in mpc_both), mpc["Tp"],
            low=1.5, high=6.0, unit="s",
            reason="paper 000's MPC parameters are lost; half and twice rovlab's 3 s, inside its sweeps' 1-8 s",
            provenance=study, affects=_MPC),
        Reconstructed(
            "mpc_R", "MPC weight on the control rate R", "design", tuple(f"{c}.R" for c in mpc_both), mpc["R"],
            low=0.1, high=10.0, quick=True,
            reason="paper 000's MPC parameters are lost; its gain sweeps span R = 0.1..10",
            provenance=study, affects=_MPC),
        Reconstructed(
            "rate_limit", "MPC bound on the thrust rate", "design", tuple(f"{c}.rate_limit" for c in mpc_both),
            mpc["rate_limit"], low=100.0, high=350.0, unit="N/s", quick=True,
            reason=("paper 000's rate bound is lost; 350 N/s is what a 0.2 s thruster lag reaches from rest "
                    "(70 N / 0.2 s), 100 N/s half rovlab's 200"),
            # the robust analysis uses the unconstrained MPC (its LTI form): the bound is not in it
            provenance=study, affects=_TABLE1 + ("gain_sweep",)),
        # ---------------------------------------------------------------- design: Table 1's rivals
        Reconstructed(
            "pid_gains", "PID gains (Table 1)", "design", ("pid.Kp", "pid.Ki", "pid.Kd"), 1.0,
            low=0.5, high=2.0, scale=True,
            reason="paper 000 Table 1 compares under 'fixed control parameters' it does not print; a factor 2",
            provenance=study, affects=_TABLE1),
        Reconstructed(
            "smc_gains", "sliding-mode gains K and lambda (Table 1)", "design", ("smc.K", "smc.lam"), 1.0,
            low=0.5, high=2.0, scale=True,
            reason="paper 000 Table 1's SMC parameters are not printed; a factor 2",
            provenance=study, affects=_TABLE1),
        Reconstructed(
            "fuzzy_gains", "fuzzy output scaling Ku (Table 1)", "design", ("fuzzy.Ku",), 1.0,
            low=0.5, high=2.0, scale=True,
            reason="paper 000 Table 1's fuzzy scalings are not printed; a factor 2",
            provenance=study, affects=_TABLE1),
        Reconstructed(
            "ppi_gains", "P-PI velocity-loop gains (Table 1)", "design", ("p-pi.Kp_vel", "p-pi.Ki_vel"), 1.0,
            low=0.5, high=2.0, scale=True,
            reason="paper 000 Table 1's P-PI gains are not printed; a factor 2",
            provenance=study, affects=_TABLE1),
        Reconstructed(
            "robust_W_I", "static thrust error r0 of the robust analysis' input-uncertainty weight", "design",
            ("robust.input_uncertainty_weight.r0",), 0.2, low=0.1, high=0.4,
            reason=("paper 000's robust-analysis weights are lost; rovlab's W_I has 20 % static thrust error "
                    "(rovlab.studies.robust), halved and doubled"),
            provenance="rovlab.studies.robust.input_uncertainty_weight (module docstring)",
            affects=("stability_limit",)),
        # ---------------------------------------------------------------- scenario
        Reconstructed(
            "current_speed", "current speed of Table 1's run and the gain sweeps", "scenario",
            ("table1.current_speed",), 0.1, low=0.05, high=0.12, unit="m/s", quick=True,
            reason=("paper 000 does not print Table 1's current; at 0.1 m/s the sway drag already takes ~73 N "
                    "of the 96 N the inclined pair gives sideways, so 0.12 m/s is near the most it can hold"),
            provenance="rovlab.sim.scenario.PRESETS['current'] (README \"Reproduction notes\")",
            affects=_TABLE1 + ("gain_sweep",)),
        Reconstructed(
            "table2_setpoint", "Table 2 set point", "scenario", ("table2.setpoint",),
            tuple(paper001.TABLE2_SETPOINT), readings=(("z = 15 m", (0.0, 0.0, 15.0, 0.0, 0.0, 0.0)),),
            reason="paper 001 sec 8's garbled '[ ]T0015.000' read as z = 1.5 m; '0015.000' could be 15 m",
            provenance="rovlab.studies.paper001.TABLE2_SETPOINT", affects=("table2",)),
        Reconstructed(
            "table2_drift", "Table 2 boat drift (x, y)", "scenario", ("table2.drift",),
            tuple(paper001.TABLE2_DRIFT), readings=(("10 m in x and y", (10.0, 10.0)), ("20 m in x only", (20.0, 0.0))),
            unit="m",
            reason="paper 001 sec 3.4 drifts the boat 0-20 m in X and Y; rovlab takes the worst case, both at 20 m",
            provenance="rovlab.studies.paper001.TABLE2_DRIFT", affects=("table2",)),
        Reconstructed(
            "table2_uncertainty", "Table 2 model error (added mass, damping factors)", "scenario",
            ("table2.uncertainty",), dict(paper001.TABLE2_UNCERTAINTY),
            readings=(("none", {"added_mass": 1.0, "damping": 1.0}),
                      ("doubled", {"added_mass": 1.4, "damping": 0.6})),
            reason="paper 001 sec 8 names 'parametric uncertainty' without sizes; none and twice rovlab's",
            provenance="rovlab.studies.paper001.TABLE2_UNCERTAINTY", affects=("table2",)),
        Reconstructed(
            "table2_reading", "how the vehicle carries the tether's static pull (Table 2)", "scenario",
            ("table2.reading",), "feasible", readings=(("literal", "literal"), ("deeper", "deeper")),
            quick=True,
            reason=("the slack cable's ~100 N pull at 100 m exceeds the 96 N the inclined pair lifts "
                    "(paper001.table2_readings): trimmed for it (feasible), as shipped (literal), or deeper"),
            provenance="rovlab.studies.paper001.table2_readings", affects=("table2",)),
        Reconstructed(
            "table2_seed", "measurement-noise realisation (a control, not a reconstruction)", "scenario",
            ("table2.seed",), 0, readings=(("seed 1", 1), ("seed 2", 2)),
            reason=("not a reconstruction: another draw of Table 2's seeded noise, to tell a reading's effect "
                    "on the ranking from chance"),
            provenance="rovlab reproduce --seed", affects=("table2",)),
    ]
    names = [e.name for e in entries]
    assert len(set(names)) == len(names), names
    for e in entries:
        unknown = [h for h in e.affects if h not in HEADLINES]
        assert not unknown, (e.name, unknown)
    return tuple(entries)
