"""Distributions over vehicle-file fields and scenario fields: one spec format for domain
randomisation (`rovlab.gym`) and Monte Carlo campaigns.

A *randomisation spec* is a mapping from a field to a distribution::

    {
        "rigid_body.mass": ("uniform", 0.8, 1.2),                  # a factor on the file's value
        "added_mass.diagonal": ("normal", 1.0, 0.1, {"bounds": (0.7, 1.3)}),
        "damping.linear": {"log-uniform": [0.5, 2.0], "per_entry": True},
        "thrusters.T1.max_thrust": ("uniform", 60.0, 70.0, {"scale": "value"}),
        "scenario.current_fraction": ("uniform", 0.0, 0.8),       # a value
        "scenario.boat_drift": 10.0,                               # fixed
    }

Keys
    A vehicle-file field in its dotted spelling (`rovlab.vehicles.spec.with_fields`:
    ``"rigid_body.mass"``, ``"damping.linear"``, ``"damping.linear.1"``,
    ``"thrusters.T3.max_thrust"``), optionally prefixed ``"vehicle."``; or ``"scenario.<name>"``
    (`SCENARIO_FIELDS`).

Values (a distribution)
    * a number: that value, always (no draw; ``{fixed = number}`` in a table);
    * a tuple / list ``(kind, a, b)`` or ``(kind, a, b, {options})``;
    * a table ``{kind: [a, b], option: value, ...}`` (how a TOML file writes it:
      ``"rigid_body.mass" = {uniform = [0.8, 1.2]}``).

    ``kind`` is ``"uniform"`` (``a`` = low, ``b`` = high), ``"normal"`` (``a`` = mean, ``b`` =
    standard deviation) or ``"log-uniform"`` (low, high > 0: uniform in log).

Options
    ``scale``: ``"factor"`` (the draw multiplies the file's value; the default for vehicle
    fields) or ``"value"`` (the draw is the value; the default, and the only choice, for
    scenario fields).  ``bounds = (low, high)``: draws outside are not made (a normal is
    truncated by inverse-CDF sampling, so the draws stay random rather than piling at a bound;
    a uniform's or log-uniform's range must lie within its bounds).  ``per_entry`` (vehicle
    fields holding a list, e.g. ``damping.linear``): one draw per entry instead of one factor for
    the whole list.

Vehicle rules
    ``rigid_body.mass`` moves the weight and the buoyancy with it (both scaled by the mass's
    factor unless they are drawn themselves), so that the file's mass-weight check (1 %) and the
    vehicle's net buoyancy ratio hold.  Fields are applied with `Vehicle.with_fields` (validated
    as a vehicle file is); the draws are made in the sorted order of the keys, one generator, so a
    seed gives the same vehicle whatever order the spec was written in.

This module does not import gymnasium.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rovlab.errors import InputError, VehicleFileError

__all__ = ["KINDS", "SCENARIO_FIELDS", "Distribution", "Randomization", "distribution", "field_value", "field_path",
           "follow_mass", "parse_randomization", "scenario_fields"]

#: distribution kinds (``"loguniform"`` is accepted for ``"log-uniform"``)
KINDS = ("uniform", "normal", "log-uniform")

#: the scenario fields a spec may draw (``scenario.<name>``), with their units and meaning
SCENARIO_FIELDS = {
    "current_speed": "m/s, the current's speed",
    "current_fraction": "the current's speed as a fraction of the vehicle's station-keeping limit in its "
                        "direction (rovlab.sim.holding.station_keeping_limit)",
    "current_direction": "rad, the sideslip of Scenario.current: with no attack, the horizontal direction the "
                         "current flows toward, from north (x) to east (y)",
    "current_attack": "rad, the angle of attack of Scenario.current (0: horizontal)",
    "boat_drift": "m, how far the boat drifts (the tether's top end)",
    "boat_drift_direction": "rad, the direction it drifts in, from north to east",
    "drift_time": "s, the time the drift takes (0: drifted from the start)",
}


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


@dataclass(frozen=True)
class Distribution:
    """One distribution of a randomisation spec (module docstring).

    Parameters
    ----------
    kind : "uniform" | "normal" | "log-uniform" | "fixed"
    a, b : low and high (uniform, log-uniform), mean and standard deviation (normal); a fixed
        value is ``a``
    scale : "factor" (a factor on the nominal value) or "value"
    bounds : (low, high) or None
    per_entry : one draw per entry of a list-valued field
    """

    kind: str
    a: float
    b: float = 0.0
    scale: str = "value"
    bounds: tuple | None = None
    per_entry: bool = False

    def sample(self, rng: np.random.Generator, size=None):
        """Draws from ``rng`` (a float, or an array of ``size``)."""
        if self.kind == "fixed":
            return self.a if size is None else np.full(size, self.a)
        if self.kind == "uniform":
            return rng.uniform(self.a, self.b, size)
        if self.kind == "log-uniform":
            return np.exp(rng.uniform(math.log(self.a), math.log(self.b), size))
        # normal, truncated to the bounds by inverse-CDF sampling
        if self.bounds is None or self.b == 0.0:
            x = rng.normal(self.a, self.b, size) if self.b > 0 else (self.a if size is None else np.full(size, self.a))
            return x if self.bounds is None else np.clip(x, *self.bounds)
        from scipy.special import ndtr, ndtri

        lo, hi = ndtr((self.bounds[0] - self.a) / self.b), ndtr((self.bounds[1] - self.a) / self.b)
        x = self.a + self.b * ndtri(rng.uniform(lo, hi, size))
        return np.clip(x, *self.bounds)

    def value(self, nominal, rng: np.random.Generator):
        """The field's value: a draw (times ``nominal`` for a factor); a list-valued nominal is
        scaled by one factor, or entry by entry when ``per_entry``."""
        if isinstance(nominal, (list, tuple)):
            nom = np.asarray(nominal, float)
            if self.scale == "value":
                d = self.sample(rng, nom.shape) if self.per_entry else np.full(nom.shape, self.sample(rng))
                return [float(x) for x in d]
            d = self.sample(rng, nom.shape) if self.per_entry else self.sample(rng)
            return [float(x) for x in np.broadcast_to(d * nom, nom.shape)]
        d = float(self.sample(rng))
        return d * float(nominal) if self.scale == "factor" else d

    @property
    def low(self) -> float:
        """The smallest value a draw can take (-inf for an unbounded normal)."""
        if self.kind == "fixed":
            return self.a
        if self.kind == "normal":
            return self.bounds[0] if self.bounds else (-math.inf if self.b > 0 else self.a)
        return self.a

    @property
    def high(self) -> float:
        """The largest value a draw can take (inf for an unbounded normal)."""
        if self.kind == "fixed":
            return self.a
        if self.kind == "normal":
            return self.bounds[1] if self.bounds else (math.inf if self.b > 0 else self.a)
        return self.b

    def to_dict(self) -> dict:
        """The table form (JSON / TOML ready)."""
        if self.kind == "fixed":
            return {"fixed": self.a, "scale": self.scale}
        out = {self.kind: [self.a, self.b], "scale": self.scale}
        if self.bounds is not None:
            out["bounds"] = list(self.bounds)
        if self.per_entry:
            out["per_entry"] = True
        return out


def distribution(spec, *, name: str = "distribution", scale: str = "value") -> Distribution:
    """Read one distribution (module docstring) for field ``name`` whose default scale is
    ``scale``.  Raises InputError naming ``name`` and what is wrong."""
    where = f"{name}"
    if _is_number(spec):
        if not math.isfinite(spec):
            raise InputError(f"{where} = {spec!r}: needs a finite number or a distribution")
        return Distribution("fixed", float(spec), scale=scale)
    opts = {}
    if isinstance(spec, dict) and "fixed" in spec:
        # the table form of a fixed value (what `Distribution.to_dict` writes)
        d = dict(spec)
        val = d.pop("fixed")
        sc = d.pop("scale", scale)
        if d or not _is_number(val) or not math.isfinite(val) or sc not in ("factor", "value"):
            raise InputError(f"{where} = {spec!r}: a fixed value is {{fixed = number, scale = 'factor' | 'value'}}")
        return Distribution("fixed", float(val), scale=sc)
    if isinstance(spec, dict):
        d = dict(spec)
        kinds = [k for k in d if k in KINDS or k == "loguniform"]
        if len(kinds) != 1:
            raise InputError(f"{where} = {spec!r}: a table needs exactly one of {', '.join(KINDS)} = [a, b]")
        kind = kinds[0]
        args = d.pop(kind)
        opts = d
        if not isinstance(args, (list, tuple)) or len(args) != 2:
            raise InputError(f"{where}: {kind} = {args!r}: needs two numbers [a, b]")
        a, b = args
    elif isinstance(spec, (list, tuple)) and spec and isinstance(spec[0], str):
        if len(spec) not in (3, 4):
            raise InputError(f"{where} = {spec!r}: needs (kind, a, b) or (kind, a, b, {{options}})")
        kind, a, b = spec[0], spec[1], spec[2]
        if len(spec) == 4:
            if not isinstance(spec[3], dict):
                raise InputError(f"{where} = {spec!r}: the fourth entry holds the options as a dict")
            opts = dict(spec[3])
    else:
        raise InputError(f"{where} = {spec!r}: needs a number, (kind, a, b[, options]) or {{kind = [a, b]}} with "
                         f"kind one of {', '.join(KINDS)}")
    kind = "log-uniform" if kind == "loguniform" else kind
    if kind not in KINDS:
        raise InputError(f"{where}: unknown distribution {kind!r}; choose one of {', '.join(KINDS)}")
    if not (_is_number(a) and _is_number(b) and math.isfinite(a) and math.isfinite(b)):
        raise InputError(f"{where}: {kind} needs two finite numbers, got {a!r}, {b!r}")
    a, b = float(a), float(b)
    unknown = sorted(set(opts) - {"scale", "bounds", "per_entry"})
    if unknown:
        raise InputError(f"{where}: unknown option(s) {unknown}; options are scale, bounds, per_entry")
    sc = opts.get("scale", scale)
    if sc not in ("factor", "value"):
        raise InputError(f"{where}: scale = {sc!r}; choose 'factor' or 'value'")
    bounds = opts.get("bounds")
    if bounds is not None:
        if (not isinstance(bounds, (list, tuple)) or len(bounds) != 2 or not all(_is_number(x) for x in bounds)
                or math.isnan(bounds[0]) or math.isnan(bounds[1]) or not bounds[0] < bounds[1]):
            raise InputError(f"{where}: bounds = {bounds!r}; needs (low, high) with low < high")
        bounds = (float(bounds[0]), float(bounds[1]))
    per_entry = opts.get("per_entry", False)
    if not isinstance(per_entry, (bool, np.bool_)):
        raise InputError(f"{where}: per_entry = {per_entry!r}; needs true or false")
    if kind in ("uniform", "log-uniform") and not a <= b:
        raise InputError(f"{where}: {kind} = [{a:g}, {b:g}]: low > high")
    if kind == "log-uniform" and a <= 0:
        raise InputError(f"{where}: log-uniform = [{a:g}, {b:g}]: needs low > 0")
    if kind == "normal" and b < 0:
        raise InputError(f"{where}: normal = [{a:g}, {b:g}]: the standard deviation must be >= 0")
    if bounds is not None:
        if kind != "normal" and not (bounds[0] <= a and b <= bounds[1]):
            raise InputError(f"{where}: {kind} = [{a:g}, {b:g}] lies outside bounds = [{bounds[0]:g}, {bounds[1]:g}]")
        if kind == "normal" and not bounds[0] <= a <= bounds[1]:
            raise InputError(f"{where}: the mean {a:g} lies outside bounds = [{bounds[0]:g}, {bounds[1]:g}]")
    return Distribution(kind, a, b, sc, bounds, bool(per_entry))


def _walk(data, dotted: str, source: str) -> tuple:
    """(value, canonical path) at a dotted vehicle-file path of ``data``: a list entry named by
    its index or its ``name`` is spelled by its index in the canonical path (``thrusters.T3`` and
    ``thrusters.02`` are ``thrusters.2``).  A path naming no field raises `VehicleFileError`."""
    cur = data
    parts = dotted.split(".")
    canonical = []
    for k, part in enumerate(parts):
        if isinstance(cur, list):
            if part.isdigit():
                i = int(part)
            else:
                named = [k for k, e in enumerate(cur) if isinstance(e, dict) and e.get("name") == part]
                if not named:
                    raise VehicleFileError(source, [(dotted, f"'{part}' is neither an index nor an entry's name")])
                i = named[0]
            if i >= len(cur):
                raise VehicleFileError(source, [(dotted, f"index {i} beyond the {len(cur)} entries")])
            cur = cur[i]
            canonical.append(str(i))
        elif isinstance(cur, dict):
            if part not in cur:
                table = ".".join(parts[:k]) or "its top level"
                raise VehicleFileError(source, [(dotted, f"names no field of the vehicle file ({table} has "
                                                         f"{', '.join(sorted(cur))})")])
            cur = cur[part]
            canonical.append(part)
        else:
            raise VehicleFileError(source, [(dotted, "goes below a value")])
    return cur, ".".join(canonical)


def field_value(data, dotted: str, source: str):
    """The value at a dotted vehicle-file path of ``data`` (a spec's model_dump); a path naming
    no field raises `VehicleFileError` (with the fields of the table it stopped in)."""
    return _walk(data, dotted, source)[0]


def field_path(data, dotted: str, source: str) -> str:
    """The canonical spelling of a dotted vehicle-file path (`_walk`): two spellings of one
    field have the same."""
    return _walk(data, dotted, source)[1]


def follow_mass(changes: dict, data) -> dict:
    """``changes`` with the mass rule of the module docstring: a drawn ``rigid_body.mass`` moves
    the weight and the buoyancy by its factor unless they are drawn themselves."""
    if "rigid_body.mass" in changes:
        k = changes["rigid_body.mass"] / float(data["rigid_body"]["mass"])
        for f in ("weight", "buoyancy"):
            nominal = data["rigid_body"].get(f)
            if f"rigid_body.{f}" not in changes and nominal is not None:
                changes[f"rigid_body.{f}"] = k * float(nominal)
    return changes


@dataclass(frozen=True)
class Randomization:
    """A parsed randomisation spec: distributions over vehicle-file fields and scenario fields.

    Build it with `parse_randomization`; `draw_vehicle` and `draw_scenario` make the draws.
    """

    vehicle: dict = field(default_factory=dict)
    scenario: dict = field(default_factory=dict)
    where: str = "randomize"

    @property
    def empty(self) -> bool:
        return not self.vehicle and not self.scenario

    @property
    def draws_vehicle(self) -> bool:
        """Whether a vehicle field is drawn (a fixed value counts: the vehicle differs from the file)."""
        return bool(self.vehicle)

    def check(self, vehicle) -> None:
        """Refuse a vehicle field that the vehicle file does not have or that is not a number (or a
        list of numbers), naming the key."""
        data = vehicle.spec.model_dump(mode="python")
        for key, d in self.vehicle.items():
            try:
                val = field_value(data, key, vehicle.source)
            except VehicleFileError as exc:
                raise InputError(f"{self.where}[{key!r}]: {exc.problems[0][1]} of {vehicle.source}") from None
            ok = _is_number(val) or (isinstance(val, list) and val and all(_is_number(x) for x in val))
            if not ok:
                raise InputError(f"{self.where}[{key!r}]: the vehicle file's value {val!r} is not a number or a "
                                 "list of numbers; draw a numeric field (or one entry of a list, e.g. "
                                 f"'{key}.0')")
            if d.per_entry and not isinstance(val, list):
                raise InputError(f"{self.where}[{key!r}]: per_entry needs a list-valued field")

    def vehicle_changes(self, vehicle, rng: np.random.Generator) -> dict:
        """The drawn field values, ``{dotted path: value}`` for `Vehicle.with_fields` (the mass
        rule of the module docstring applied)."""
        data = vehicle.spec.model_dump(mode="python")
        changes = {}
        for key in sorted(self.vehicle):
            changes[key] = self.vehicle[key].value(field_value(data, key, vehicle.source), rng)
        return follow_mass(changes, data)

    def draw_vehicle(self, vehicle, rng: np.random.Generator):
        """(vehicle with drawn fields, the changes); the vehicle itself when no field is drawn.

        A tether fit is carried over when no ``tether.*`` field is drawn (the cable is the same);
        otherwise it is fitted again (`rovlab.sim.tether.with_tether`, tens of ms)."""
        if not self.vehicle:
            return vehicle, {}
        changes = self.vehicle_changes(vehicle, rng)
        try:
            v = vehicle.with_fields(changes)
        except VehicleFileError as exc:
            msg = "; ".join(f"{p}: {m}" for p, m in exc.problems)
            raise InputError(f"{self.where}: the drawn vehicle {_short(changes)} is not a valid vehicle file ({msg}); "
                             "narrow the distributions or give bounds") from None
        if vehicle.tether_fit is not None:
            if any(k.startswith("tether.") for k in changes):
                from rovlab.sim.tether import with_tether

                v = with_tether(v)
            else:
                v = v.with_tether_fit(vehicle.tether_fit)
        return v, changes

    def draw_scenario(self, rng: np.random.Generator) -> dict:
        """The drawn scenario values ``{name: float}`` (names of `SCENARIO_FIELDS`, without the
        ``scenario.`` prefix), in sorted order of the names."""
        return {k: float(self.scenario[k].sample(rng)) for k in sorted(self.scenario)}

    def to_dict(self) -> dict:
        out = {k: d.to_dict() for k, d in sorted(self.vehicle.items())}
        out.update({f"scenario.{k}": d.to_dict() for k, d in sorted(self.scenario.items())})
        return out


def _short(changes: dict) -> str:
    return "{" + ", ".join(f"{k} = {v:.4g}" if _is_number(v) else f"{k} = {v}" for k, v in changes.items()) + "}"


def parse_randomization(spec: dict | None, *, where: str = "randomize",
                        scenario_fields: tuple = tuple(SCENARIO_FIELDS)) -> Randomization:
    """Read a randomisation spec (module docstring).  A value of None removes a key (so that a
    caller's spec can switch off a default).

    Raises
    ------
    InputError
        Not a mapping, an unknown scenario field, a bad distribution (naming the key), or both
        ``scenario.current_speed`` and ``scenario.current_fraction``.
    """
    if spec is None:
        return Randomization(where=where)
    if not isinstance(spec, dict):
        raise InputError(f"{where} = {spec!r}: needs a dict of field -> distribution, e.g. "
                         "{'rigid_body.mass': ('uniform', 0.8, 1.2)}")
    veh, scen = {}, {}
    for key, d in spec.items():
        if not isinstance(key, str) or not key:
            raise InputError(f"{where}: key {key!r} is not a field name")
        if d is None:
            continue
        if key.startswith("scenario."):
            name = key.partition(".")[2]
            if name not in scenario_fields:
                raise InputError(f"{where}[{key!r}]: unknown scenario field; choose one of "
                                 f"{', '.join('scenario.' + s for s in scenario_fields)}")
            dist = distribution(d, name=f"{where}[{key!r}]", scale="value")
            if dist.scale != "value":
                raise InputError(f"{where}[{key!r}]: scenario fields take values (scale = 'value')")
            scen[name] = dist
        else:
            path = key.removeprefix("vehicle.")
            veh[path] = distribution(d, name=f"{where}[{key!r}]", scale="factor")
    if "current_speed" in scen and "current_fraction" in scen:
        raise InputError(f"{where}: give scenario.current_speed or scenario.current_fraction, not both")
    return Randomization(veh, scen, where)


def scenario_fields(values: dict, *, current_limit=None) -> dict:
    """`rovlab.sim.scenario.Scenario` fields from drawn scenario values (`Randomization.draw_scenario`).

    Parameters
    ----------
    values : {name: value} of `SCENARIO_FIELDS`
    current_limit : callable(direction, attack) -> m/s, the station-keeping limit a
        ``current_fraction`` multiplies (needed only then)

    Returns
    -------
    dict with ``current`` = (speed, attack, direction) (m/s, rad, rad: Scenario's (speed, attack,
    sideslip)) when a current field is given, ``boat_drift`` = (dx, dy) and ``drift_time``.
    """
    out = {}
    direction = float(values.get("current_direction", 0.0))
    attack = float(values.get("current_attack", 0.0))
    if "current_fraction" in values:
        if current_limit is None:
            raise InputError("scenario.current_fraction needs the vehicle's station-keeping limit (current_limit)")
        speed = float(values["current_fraction"]) * float(current_limit(direction, attack))
    else:
        speed = values.get("current_speed")
    if speed is not None or "current_direction" in values or "current_attack" in values:
        speed = float(speed or 0.0)
        if speed < 0:
            raise InputError(f"scenario.current: drew a negative speed {speed:g} m/s; bound the distribution at 0")
        out["current"] = (speed, attack, direction)
    if "boat_drift" in values or "boat_drift_direction" in values:
        dist = float(values.get("boat_drift", 0.0))
        ang = float(values.get("boat_drift_direction", 0.0))
        out["boat_drift"] = (dist * math.cos(ang), dist * math.sin(ang))
    if "drift_time" in values:
        if values["drift_time"] < 0:
            raise InputError(f"scenario.drift_time: drew {values['drift_time']:g} s; it must be >= 0")
        out["drift_time"] = float(values["drift_time"])
    return out
