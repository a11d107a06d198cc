"""`SweepSpec`: a parameter sweep or Monte Carlo study described in a TOML file.

A sweep varies controller design parameters, scenario fields and the vehicle's parametric
uncertainty (paper 000's gain sweeps; paper 001 sec 8's added-mass and damping errors) and runs
one closed-loop simulation per combination.  This module reads and checks the file and expands it
into a deterministic list of `Case` objects; `rovlab.studies.sweep.engine.run_sweep` runs them.

The format is documented in ``docs/sweep.md``.  Every problem found in a spec file raises
`rovlab.errors.InputError` naming the file and the key, before any simulation is run: the keys
and the kind of every value when it is read, then every case's values against what they set
(`check_cases`: the design parameters against the ranges of `rovlab.presets`, each case's
scenario as `Scenario` builds it, the perturbation factors, the memory of each case's run and
the step it can be integrated with, the memory of the summary of all cases), so that a value
which cannot be used is refused with its key, its value and, for a drawn one, its case, before
a cluster starts.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rovlab.errors import InputError, RovlabError

__all__ = ["Case", "Distribution", "SweepSpec", "load_sweep_spec", "check_cases", "record_steps", "NAMESPACES",
           "VEHICLE_FACTORS"]

#: the parameter namespaces of [grid] and [monte_carlo] keys
NAMESPACES = ("controller", "scenario", "vehicle")
#: the largest factor a sweep takes on a vehicle-file field (beyond: a value meant, refused)
MAX_FIELD_FACTOR = 10.0
#: the `Vehicle.perturbed` factors a sweep can vary (``vehicle.added_mass``, ``vehicle.damping``)
VEHICLE_FACTORS = ("added_mass", "damping")
#: the special scenario parameter: the current's speed, keeping the scenario's attack and sideslip
CURRENT_SPEED = "current_speed"
#: the special scenario parameter of the record interval (s): each case's run records one sample
#: every ``record_every`` seconds, a whole multiple of ``dt`` (and the last one), as ``rovlab
#: simulate --record-every`` does; not a `Scenario` field (the simulation takes it beside the
#: scenario), default every step
RECORD_EVERY = "record_every"
#: the scenario parameters a spec takes beyond the `Scenario` fields
_EXTRA_SCENARIO = (CURRENT_SPEED, RECORD_EVERY)
#: the distributions of [monte_carlo] and the number of numbers each takes
DISTRIBUTIONS = {"uniform": 2, "normal": 2, "loguniform": 2, "integers": 2, "choice": None}
#: a bound of a ``scenario.current_speed`` distribution given by name: the fastest current the
#: nominal vehicle can hold station in, in the base scenario's current direction at its set
#: point's heading (`rovlab.sim.holding.station_keeping_limit`), resolved when the spec is read
STATION_KEEPING_LIMIT = "station_keeping_limit"
#: draws of a bounded distribution before the spec is refused as unsatisfiable
MAX_REJECTIONS = 1000
#: refuse specs that expand to more cases than this (a typo such as a 1000-value list in each of
#: four keys would otherwise build 1e12 Case objects before anything is reported)
MAX_CASES = 1_000_000
#: what one case costs the client that runs a sweep (its Case, its record as read back, its row
#: of the summary and its share of summary.json / summary.csv): 21 kB measured with tracemalloc
#: on 2000 PID cases, rounded up
CLIENT_BYTES_PER_CASE = 32 * 1024
#: distinct (added_mass, damping, dt) combinations whose fastest mode is checked one by one; above
#: this the extreme combination (smallest added mass, largest damping, longest step) stands for all
MAX_STEP_CHECKS = 200
#: version of the spec.json layout; a change of the case expansion must bump it so that an old
#: sweep folder is not resumed with differently numbered cases
SPEC_FORMAT = 1

_TOP_LEVEL = ("vehicle", "vehicle_changes", "controller", "controller_dt", "controller_params", "scenario", "scenario_overrides",
              "grid", "monte_carlo", "sweep")
_SWEEP_KEYS = ("one_at_a_time",)


def _scenario_fields() -> dict[str, dataclasses.Field]:
    from rovlab.sim.scenario import Scenario

    # meta is free-form provenance, not something a simulation responds to
    return {f.name: f for f in dataclasses.fields(Scenario) if f.name != "meta"}


def _default_of(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default if f.default is not None else ()
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else None


def _is_real(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def record_steps(seconds, dt: float, *, name: str = RECORD_EVERY, dt_name: str = "dt") -> int:
    """A record interval in seconds as a whole number of integration steps of ``dt``.

    The rule of ``rovlab simulate --record-every`` and of a sweep's ``record_every``: the
    interval must be a whole multiple of the step (to within 1e-9 of it), so the recorded
    samples are the states at those steps and nothing is interpolated.

    Parameters
    ----------
    seconds : float or None
        The interval (s); None: every step (1).
    dt : float
        The integration step (s).
    name, dt_name : str
        How the message names the interval and the step (``--record-every`` and ``--dt`` on
        the command line).

    Returns
    -------
    int
        Steps per recorded sample (``record_every`` of `rovlab.sim.simulate.simulate`).

    Raises
    ------
    InputError
        ``seconds`` is not a number > 0, or not a whole multiple of ``dt``: the message names
        both and the nearest interval that is.
    """
    if seconds is None:
        return 1
    if not _is_real(seconds) or not math.isfinite(seconds) or not seconds > 0:
        raise InputError(f"{name} = {_plain(seconds)!r}: must be a number of seconds > 0, a whole multiple of the "
                         f"step {dt_name} {dt:g} s")
    k = round(seconds / dt)
    if k < 1 or abs(k * dt - seconds) > 1e-9 * max(seconds, dt):
        raise InputError(f"{name} {seconds:g} s: must be a whole multiple of the step {dt_name} {dt:g} s "
                         f"(e.g. {max(k, 1) * dt:g})")
    return int(k)


def _plain(v):
    """A TOML / numpy value as plain, JSON-ready Python (tuples become lists; an infinite bound,
    such as ``vmax = inf``, becomes the string ``"inf"``, which the designs read back)."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    return v


@dataclass(frozen=True)
class Distribution:
    """One sampling distribution of a [monte_carlo] parameter.

    Parameters
    ----------
    kind : {"uniform", "normal", "loguniform", "integers", "choice"}
        ``uniform = [low, high]``, ``normal = [mean, std]``, ``loguniform = [low, high]`` (low > 0:
        uniform in log, for a factor or a gain spanning decades), ``integers = [low, high]`` (both
        ends included) or ``choice = [value, ...]`` (each equally likely).
    args : tuple
        The numbers (or, for ``choice``, the values) of the file.
    bounds : tuple or None
        ``bounds = [low, high]`` beside the distribution: a draw outside is drawn again (the
        distribution truncated, not clipped, so no mass piles up at a bound).
    scale : None, "factor" or "value"
        For a vehicle-file field (``vehicle.<dotted path>``): whether a draw multiplies the file's
        value (``"factor"``, the default, as `rovlab.sim.distributions` reads a randomisation
        spec) or is the value (``scale = "value"``).  None for every other parameter.
    """

    kind: str
    args: tuple
    bounds: tuple | None = None
    scale: str | None = None

    def _draw(self, rng: np.random.Generator):
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "normal":
            return float(rng.normal(self.args[0], self.args[1]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.args[0]), math.log(self.args[1]))))
        if self.kind == "integers":
            return int(rng.integers(self.args[0], self.args[1] + 1))
        # choice: index, not rng.choice, so a list of lists or of mixed types keeps its values
        return _plain(self.args[int(rng.integers(len(self.args)))])

    def sample(self, rng: np.random.Generator):
        """One draw from ``rng`` as a plain Python value (within ``bounds``)."""
        if self.bounds is None:
            return self._draw(rng)
        lo, hi = self.bounds
        for _ in range(MAX_REJECTIONS):
            x = self._draw(rng)
            if lo <= x <= hi:
                return x
        raise InputError(f"{self.to_dict()}: no draw within bounds {list(self.bounds)} in {MAX_REJECTIONS} tries")

    def to_dict(self) -> dict:
        out = {self.kind: _plain(list(self.args))}
        if self.bounds is not None:
            out["bounds"] = list(self.bounds)
        if self.scale is not None:
            out["scale"] = self.scale
        return out


@dataclass(frozen=True)
class Case:
    """One simulation of a sweep.

    Parameters
    ----------
    case_id : str
        Stable name, ``"c0007"`` for the eighth case of the expansion (zero-padded to the width
        of the largest index, at least four digits); it names the case's result file.
    params : dict
        The swept parameters of this case, ``{"controller.Kp": 150, ...}``; parameters not listed
        keep their spec value (one-at-a-time cases list only the one parameter they vary).
    varied : str or None
        One-at-a-time sweeps: the parameter this case varies; otherwise None.
    """

    case_id: str
    params: dict
    varied: str | None = None

    def to_dict(self) -> dict:
        out = {"case_id": self.case_id, "params": _plain(self.params)}
        if self.varied is not None:
            out["varied"] = self.varied
        return out


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep specification (see `load_sweep_spec` and ``docs/sweep.md``).

    Parameters
    ----------
    source : str
        The spec file.
    controller : str
        A name of `rovlab.presets.CONTROLLERS`.
    controller_params : dict
        Design parameters fixed for every case (``[controller_params]``); the swept
        ``controller.*`` values are applied on top, everything else follows the family's rule.
    scenario : str
        The scenario as written: a preset name or a file path (relative to the spec file).
    scenario_fields : dict
        The base scenario every case starts from (preset or file, then ``[scenario_overrides]``
        and ``controller_dt`` applied), as `Scenario` keyword arguments (JSON-ready).  The cases
        are built from this, so workers never read the scenario file.
    vehicle : str or None
        The vehicle file as written, or a shipped vehicle's name (None: the shipped RRC ROV II).
    vehicle_name : str
        The vehicle's name (recorded in every case file).
    vehicle_source : str
        The vehicle file actually read (resolved path).
    vehicle_text : str
        Its content; the workers build the vehicle from it, so they need no shared file system.
    vehicle_sha256 : str
        SHA-256 of ``vehicle_text`` (part of `to_dict`, so a changed vehicle file is noticed on
        resume).
    mode : {"grid", "one_at_a_time", "monte_carlo"}
    grid : dict of str to tuple
        ``grid`` and ``one_at_a_time``: the values of each parameter, in file order.
    distributions : dict of str to Distribution
        ``monte_carlo``: the distribution of each parameter, in file order.
    n, seed : int or None
        ``monte_carlo``: number of samples and the seed of `numpy.random.default_rng`.
    entries : dict
        The file's content as read (JSON-ready); `to_dict` records it in ``spec.json``.
    record_every : float or None
        ``[scenario_overrides] record_every``: the record interval of every case's run (s, a
        whole multiple of the scenario's ``dt``); None: every step.  A swept
        ``scenario.record_every`` overrides it per case (`case_record_steps`).
    """

    source: str
    controller: str
    scenario: str
    scenario_fields: dict
    vehicle: str | None
    vehicle_source: str
    vehicle_text: str = field(repr=False)
    vehicle_sha256: str
    mode: str
    vehicle_name: str = ""
    controller_params: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    distributions: dict = field(default_factory=dict)
    n: int | None = None
    seed: int | None = None
    entries: dict = field(default_factory=dict, repr=False)
    record_every: float | None = None
    #: ``[vehicle_changes]``: vehicle-file fields set for every case (`Vehicle.with_fields`, so the
    #: file's rules check them), e.g. another reading of a value the file assumes
    vehicle_changes: dict = field(default_factory=dict)

    @property
    def parameters(self) -> tuple[str, ...]:
        """The swept parameter names, in file order."""
        return tuple(self.distributions) if self.mode == "monte_carlo" else tuple(self.grid)

    @property
    def controller_dt(self) -> float:
        """The controller sample time of the base scenario (s)."""
        return float(self.scenario_fields["controller_dt"])

    def base_scenario(self):
        """The `Scenario` every case starts from."""
        from rovlab.sim.scenario import Scenario

        return Scenario(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in self.scenario_fields.items()})

    def _draw(self, name: str, d: Distribution, rng):
        try:
            return d.sample(rng)
        except InputError as exc:
            raise InputError(f"{self.source}: {_key('monte_carlo', name)}: {exc}") from None

    def field_scale(self, name: str) -> str:
        """How a case's value of the vehicle-file field ``name`` (``vehicle.<path>``) applies:
        ``"factor"`` (on the file's value; every grid value) or ``"value"``."""
        d = self.distributions.get(name)
        return (d.scale or "factor") if d is not None else "factor"

    def case_vehicle_changes(self, params: dict, vehicle) -> dict:
        """The vehicle-file changes of a case's ``vehicle.<path>`` parameters for
        `Vehicle.with_fields` of ``vehicle`` (the nominal one): each value times the file's
        value, or as it is (`field_scale`), and a drawn mass carrying the weight and buoyancy
        with it (`rovlab.sim.distributions.follow_mass`)."""
        from rovlab.sim.distributions import field_value, follow_mass

        fields = [(name, v) for name, v in params.items()
                  if name.startswith("vehicle.") and name[8:] not in VEHICLE_FACTORS]
        if not fields:
            return {}    # (the common case: no dump of the vehicle file per case)
        data = vehicle.spec.model_dump(mode="python")
        changes = {}
        for name, v in fields:
            path = name[8:]
            nominal = field_value(data, path, vehicle.source)
            changes[path] = float(v) * float(nominal) if self.field_scale(name) == "factor" else v
        return follow_mass(changes, data) if changes else changes

    def case_scenario(self, params: dict, base=None):
        """The `Scenario` of a case: the base scenario (or ``base``) with the case's
        ``scenario.*`` values (``scenario.current_speed`` replaces the current's speed and keeps
        its attack and sideslip).  Raises InputError naming a field whose value it refuses."""
        fields = {k.partition(".")[2]: v for k, v in params.items() if k.startswith("scenario.")}
        return _with_scenario_values(self.base_scenario() if base is None else base, fields)

    def case_record_steps(self, params: dict, scenario) -> int:
        """Integration steps between the recorded samples of a case's run: its
        ``scenario.record_every`` (or the spec's `record_every`) in steps of the case's
        ``scenario.dt`` (`record_steps`; 1 without one).  Raises InputError naming both when the
        interval is not a whole multiple of the step."""
        seconds = params.get(f"scenario.{RECORD_EVERY}", self.record_every)
        return record_steps(seconds, scenario.dt, name=RECORD_EVERY, dt_name="dt")

    def cases(self) -> list[Case]:
        """The cases of the sweep, in a fixed order (the same spec always gives the same list).

        ``grid``: the Cartesian product of the value lists, the last key varying fastest.
        ``one_at_a_time``: each key's values in turn, the other parameters at their spec values.
        ``monte_carlo``: ``n`` draws from ``numpy.random.default_rng(seed)``, case by case and
        within a case in key order, so the first k cases do not depend on ``n``.
        """
        if self.mode == "monte_carlo":
            rng = np.random.default_rng(self.seed)
            rows = [{k: self._draw(k, d, rng) for k, d in self.distributions.items()} for _ in range(self.n)]
            varied = [None] * len(rows)
        elif self.mode == "one_at_a_time":
            rows, varied = [], []
            for k, values in self.grid.items():
                rows += [{k: _plain(v)} for v in values]
                varied += [k] * len(values)
        else:
            keys = list(self.grid)
            rows = [dict(zip(keys, map(_plain, combo))) for combo in itertools.product(*self.grid.values())]
            varied = [None] * len(rows)
        width = max(4, len(str(max(len(rows) - 1, 0))))
        return [Case(f"c{i:0{width}d}", p, v) for i, (p, v) in enumerate(zip(rows, varied))]

    def to_dict(self) -> dict:
        """What identifies the sweep (written to ``spec.json``; a resume needs it unchanged).

        File paths appear as written, not resolved, so a sweep folder can be resumed after the
        project is moved; the vehicle enters by its content hash and the scenario by its resolved
        fields, so an edited vehicle or scenario file is noticed.
        """
        return {
            "format": SPEC_FORMAT,
            "entries": self.entries,
            "vehicle_sha256": self.vehicle_sha256,
            "base_scenario": _plain(self.scenario_fields),
            "mode": self.mode,
            "parameters": list(self.parameters),
            "n_cases": self.n_cases(),
        }

    def n_cases(self) -> int:
        """The number of cases `cases` returns (without building them)."""
        if self.mode == "monte_carlo":
            return int(self.n)
        sizes = [len(v) for v in self.grid.values()]
        return sum(sizes) if self.mode == "one_at_a_time" else math.prod(sizes)


# --------------------------------------------------------------------------------------- loading
class _Reader:
    """Builds the messages of one spec file: ``FILE: KEY: what is wrong``."""

    def __init__(self, path: Path):
        self.path = path
        #: the controlled DOFs of the spec's vehicle, once read (per-channel values are checked against it)
        self.n_channels = None
        #: the base Scenario, once read (scenario values are checked by building it with them)
        self.base_scenario = None
        #: the Vehicle, once read
        self.vehicle = None
        #: ``[scenario_overrides] record_every`` (s), once read
        self.record_every = None

    def error(self, key: str, msg: str) -> InputError:
        return InputError(f"{self.path}: {key}: {msg}" if key else f"{self.path}: {msg}")


def _key(section: str, name: str) -> str:
    # the TOML spelling of a parameter key, so the message can be pasted back into a search
    return f'{section}."{name}"'


def _flatten(section_data: dict, section: str, r: _Reader, *, leaf) -> dict:
    """Parameter keys as ``namespace.name`` whether the file quotes them or uses dotted keys.

    ``"controller.Kp" = [...]`` and ``controller.Kp = [...]`` are the same parameter; TOML turns
    the second into nested tables, which this undoes.  ``leaf(value)`` says whether a table is a
    value (a distribution) rather than a level of nesting.
    """
    out = {}

    def walk(prefix, d):
        for k, v in d.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict) and not leaf(v):
                walk(name, v)
            else:
                if name in out:
                    raise r.error(_key(section, name), "given twice (once quoted, once as a dotted key)")
                out[name] = v

    walk("", section_data)
    return out


def _check_parameter_name(name: str, controller: str, section: str, r: _Reader) -> None:
    from rovlab.presets import parameter_names

    key = _key(section, name)
    ns, _, pname = name.partition(".")
    if ns not in NAMESPACES or not pname:
        raise r.error(key, f"unknown parameter namespace {ns!r}; a parameter is controller.<name>, "
                           f"scenario.<field>, vehicle.{{{', '.join(VEHICLE_FACTORS)}}} or "
                           "vehicle.<vehicle-file field>")
    if ns == "controller":
        known = parameter_names(controller)
        if pname not in known:
            listed = ", ".join(known) or "none (its gains are fixed)"
            raise r.error(key, f"controller {controller!r} has no design parameter {pname!r} "
                               f"(its parameters: {listed})")
    elif ns == "scenario":
        fields = _scenario_fields()
        field_name, dot, index = pname.partition(".")
        if dot:
            # one entry of a list field: scenario.boat_drift.0, scenario.eta_ref.5
            if field_name not in fields or not isinstance(_default_of(fields[field_name]), tuple):
                raise r.error(key, f"{field_name!r} is not a list field of the Scenario; an entry is "
                                   "scenario.<list field>.<index> (boat_drift, eta_ref, nu_ref, current, "
                                   "external_wrench, noise_std, x0, eta_ref0)")
            if not index.isdigit():
                raise r.error(key, f"{index!r} is not an index (0, 1, ...) of scenario.{field_name}")
            return
        if pname not in fields and pname not in _EXTRA_SCENARIO:
            raise r.error(key, f"unknown scenario field {pname!r}; Scenario fields are "
                               f"{', '.join(sorted(fields))}, and {' and '.join(_EXTRA_SCENARIO)}")
    elif pname not in VEHICLE_FACTORS:
        try:
            vehicle_field(r.vehicle, pname)
        except ValueError as exc:
            raise r.error(key, f"{exc}; a sweep varies vehicle.{' or vehicle.'.join(VEHICLE_FACTORS)} (factors of "
                               "Vehicle.perturbed) or a number of the vehicle file by its dotted path "
                               "(vehicle.rigid_body.mass, vehicle.thrusters.0.max_thrust, "
                               "vehicle.damping.linear.1)") from None


def _check_overlaps(names: list, section: str, r: _Reader) -> None:
    """Refuse two parameters of a case that set the same value (one would silently win): a
    scenario list field and one of its entries (``scenario.boat_drift`` and
    ``scenario.boat_drift.0``), one entry spelled twice (``.0`` and ``.00``; a vehicle-file field
    by index and by name, ``thrusters.0`` and ``thrusters.T1``), or the current's speed set by
    ``scenario.current_speed`` and by ``scenario.current`` or its entry 0."""
    from rovlab.sim.distributions import field_path

    fields: dict = {}
    data = None
    for n in names:
        path = n.partition(".")[2]
        if not n.startswith("vehicle.") or path in VEHICLE_FACTORS:
            continue
        if data is None:
            data = r.vehicle.spec.model_dump(mode="python")
        other = fields.setdefault(field_path(data, path, r.vehicle.source), n)
        if other != n:
            raise r.error(_key(section, n), f"is the vehicle-file field {other} names again; give it once")
    whole = {n.partition(".")[2] for n in names if n.startswith("scenario.") and "." not in n.partition(".")[2]}
    entries: dict = {}
    for n in names:
        field_name, dot, index = n.partition(".")[2].partition(".")
        if not n.startswith("scenario.") or not dot:
            continue
        if field_name in whole:
            raise r.error(_key(section, n), f"sets entry {int(index)} of scenario.{field_name}, which is swept "
                                             f"whole as well; sweep the list or its entries, not both")
        other = entries.setdefault((field_name, int(index)), n)
        if other != n:
            raise r.error(_key(section, n), f"is the entry {other} names again; give it once")
    if f"scenario.{CURRENT_SPEED}" in names:
        for other in ("scenario.current", *(n for (f, i), n in entries.items() if (f, i) == ("current", 0))):
            if other in names:
                raise r.error(_key(section, f"scenario.{CURRENT_SPEED}"),
                              f"cannot be swept together with {other} (both set the current's speed)")


def vehicle_field(vehicle, path: str):
    """The value of the vehicle file's field at the dotted ``path`` (the spelling of
    `rovlab.vehicles.spec.with_fields`: a key per table, an index or a thruster's name per list
    entry).  A sweep draws numbers: ``ValueError`` says why ``path`` names none."""
    from rovlab.errors import VehicleFileError
    from rovlab.sim.distributions import field_value

    try:
        cur = field_value(vehicle.spec.model_dump(mode="python"), path, vehicle.source)
    except VehicleFileError as exc:
        raise ValueError(f"{path!r}: {exc.problems[0][1]}") from None
    if isinstance(cur, bool) or not isinstance(cur, (int, float)):
        raise ValueError(f"vehicle-file field {path!r} holds {type(cur).__name__} {cur!r}, not a number"
                         + (" (give one entry: .0, .1, ...)" if isinstance(cur, list) else ""))
    return cur


def _is_integer_parameter(name: str, controller: str, vehicle=None) -> bool:
    """Whether a parameter only takes whole numbers (MPC horizon N, H-infinity order, seed, a
    whole-number field of the vehicle file)."""
    from rovlab.presets import PRESETS

    ns, _, pname = name.partition(".")
    if ns == "vehicle" and pname not in VEHICLE_FACTORS and vehicle is not None:
        return isinstance(vehicle_field(vehicle, pname), int)
    if ns == "controller":
        return PRESETS[controller].param(pname).kind in ("int", "order")
    if ns == "scenario" and pname in _scenario_fields():
        d = _scenario_fields()[pname].default
        return isinstance(d, int) and not isinstance(d, bool)
    return False


def _check_value(name: str, value, controller: str, key: str, r: _Reader, case: str = "",
                 scale: str = "factor") -> None:
    """Refuse a value its parameter cannot take: a design parameter outside its kind or range
    (`rovlab.presets.check_parameters`, the range each family's design checks), a scenario
    value the `Scenario` refuses (built from the spec's base scenario with the value set), a
    perturbation factor that is not a finite number > 0 (`Vehicle.perturbed`), a vehicle-file
    field's value (``scale``: the value is a factor on the file's, or the value) the file's rules
    refuse.  ``case`` names the case of a drawn value."""
    from rovlab.presets import check_parameters

    ns, _, pname = name.partition(".")
    at = f"case {case}: " if case else ""
    if isinstance(value, float) and not math.isfinite(value) and ns != "controller":
        raise r.error(key, f"{at}value {_plain(value)!r} is not a finite number")
    if ns == "controller":
        try:
            check_parameters(controller, {pname: value}, r.n_channels)
        except InputError as exc:
            raise r.error(key, f"{at}value {value!r}: {exc}") from None
        except (TypeError, ValueError):
            raise r.error(key, f"{at}value {value!r} is not a number or a list of numbers") from None
    elif ns == "vehicle" and pname not in VEHICLE_FACTORS:
        # a vehicle-file field: a factor on the file's value (a grid's values; a [monte_carlo]
        # choice by its scale), checked as the file would be with the value it makes
        if not _is_real(value) or not math.isfinite(value):
            raise r.error(key, f"{at}value {value!r} is not a finite number (vehicle-file field {pname})")
        from rovlab.sim.distributions import field_value, follow_mass

        data = r.vehicle.spec.model_dump(mode="python")
        nominal = field_value(data, pname, r.vehicle.source)
        if scale == "factor" and abs(value) > MAX_FIELD_FACTOR:
            # mass = [100, 120] meant as kilograms would make a 12 t vehicle the rules accept
            raise r.error(key, f"{at}value {value!r} is a factor on the file's {pname} ({nominal!r}), making "
                               f"{value * nominal!r}: a factor beyond {MAX_FIELD_FACTOR:g} is taken for a value "
                               "given by mistake; draw values with scale = \"value\" in [monte_carlo] (a grid's "
                               "values are factors)")
        made = value * nominal if scale == "factor" else value
        try:
            r.vehicle.with_fields(follow_mass({pname: made}, data))
        except RovlabError as exc:
            how = f"a factor on the file's {pname} makes {made!r}" if scale == "factor" else "the value"
            raise r.error(key, f"{at}value {value!r} ({how}): {exc}") from None
    elif ns == "vehicle":
        if not _is_real(value) or not math.isfinite(value) or not value > 0:
            raise r.error(key, f"{at}value {value!r} is not a finite number > 0: vehicle.{pname} is a factor on "
                               f"the vehicle's {pname.replace('_', ' ')} (1: as in the file)")
    elif pname == RECORD_EVERY:
        # a number of seconds here; whether it is a whole multiple of the case's step is checked
        # case by case (`_check_cases`), since dt may be swept too
        if not _is_real(value) or not math.isfinite(value) or not value > 0:
            raise r.error(key, f"{at}value {_plain(value)!r}: scenario.{RECORD_EVERY} is a record interval in "
                               "seconds, a number > 0 (a whole multiple of dt)")
    elif r.base_scenario is not None:
        try:
            _with_scenario_values(r.base_scenario, {pname: value})
        except InputError as exc:
            raise r.error(key, f"{at}value {value!r}: {exc}") from None
        except (TypeError, ValueError) as exc:
            raise r.error(key, f"{at}value {value!r}: scenario.{pname}: {exc}") from None


def _with_scenario_values(base, fields: dict):
    """``base`` (a Scenario) with a case's ``scenario.*`` values: `Scenario` fields as given
    (lists as tuples), ``current_speed`` replacing the current's speed (attack and sideslip
    kept).  Raises InputError naming the field a value is refused by."""
    fields = {k: (tuple(v) if isinstance(v, list) else v) for k, v in fields.items()}
    entries = {k: fields.pop(k) for k in [k for k in fields if "." in k]}
    for k, v in entries.items():
        name, _, index = k.partition(".")
        cur = fields.get(name, getattr(base, name))
        if cur is None and name in ("x0", "eta_ref0"):
            cur = (0.0,) * (12 if name == "x0" else 6)
        cur = list(cur)
        i = int(index)
        if i >= len(cur):
            raise InputError(f"scenario.{k}: index {i} beyond the {len(cur)} entries of scenario.{name}")
        cur[i] = v
        fields[name] = tuple(cur)
    fields.pop(RECORD_EVERY, None)  # the simulation's, not the scenario's (`SweepSpec.case_record_steps`)
    speed = fields.pop(CURRENT_SPEED, None)
    if speed is not None and (not _is_real(speed) or not math.isfinite(speed)):
        raise InputError(f"scenario.{CURRENT_SPEED}: needs a finite number >= 0 (m/s), got {speed!r}")
    sc = dataclasses.replace(base, **fields) if fields else base
    if speed is not None:
        sc = dataclasses.replace(sc, current=(speed, sc.current[1], sc.current[2]))
    return sc


def _read_grid(data, controller: str, r: _Reader) -> dict:
    if not isinstance(data, dict):
        raise r.error("grid", "must be a table of parameter = [values]")
    flat = _flatten(data, "grid", r, leaf=lambda v: bool(set(v) & set(DISTRIBUTIONS)))
    if not flat:
        raise r.error("grid", "no parameters; list at least one, e.g. \"controller.Kp\" = [100, 150]")
    out = {}
    for name, values in flat.items():
        key = _key("grid", name)
        _check_parameter_name(name, controller, "grid", r)
        if isinstance(values, dict):
            raise r.error(key, "a distribution belongs in [monte_carlo]; [grid] takes a list of values")
        if not isinstance(values, list):
            raise r.error(key, f"must be a list of values, e.g. [{values!r}], got {values!r}")
        if not values:
            raise r.error(key, "empty list; give at least one value")
        for v in values:
            _check_value(name, v, controller, key, r)
        out[name] = tuple(values)
    return out


def _read_distribution(name: str, d, controller: str, r: _Reader) -> Distribution:
    key = _key("monte_carlo", name)
    field = name.startswith("vehicle.") and name.partition(".")[2] not in VEHICLE_FACTORS
    scale = None
    if isinstance(d, dict) and "scale" in d:
        d = dict(d)
        scale = d.pop("scale")
        if not field:
            raise r.error(key, "scale applies to vehicle-file fields (vehicle.<dotted path>) only")
        if scale not in ("factor", "value"):
            raise r.error(key, f"scale = {scale!r}; choose \"factor\" (a factor on the file's value, the "
                               "default) or \"value\"")
    dist = _read_distribution_kind(name, d, controller, r, key, scale or "factor")
    if field:
        dist = dataclasses.replace(dist, scale=scale or "factor")
        # the distribution's ends (or bounds) as the vehicle file would take them
        ends = dist.bounds or (dist.args if dist.kind in ("uniform", "loguniform", "integers") else ())
        for v in ends:
            _check_value(name, v, controller, key, r, scale=dist.scale)
    return dist


def _read_distribution_kind(name: str, d, controller: str, r: _Reader, key: str, scale: str) -> Distribution:
    kinds = ", ".join(f"{k} = [...]" for k in DISTRIBUTIONS)
    if isinstance(d, dict) and "bounds" in d:
        d = dict(d)
        bounds = d.pop("bounds")
        if (not isinstance(bounds, list) or len(bounds) != 2 or not all(_is_real(b) and math.isfinite(b) for b in bounds)
                or bounds[0] >= bounds[1]):
            raise r.error(key, f"bounds = {bounds!r}: needs two finite numbers [low, high] with low < high")
    else:
        bounds = None
    if not isinstance(d, dict) or len(d) != 1:
        raise r.error(key, f"must be a distribution, one of {{{kinds}}} (and optionally bounds = [low, high]), "
                           f"got {d!r}")
    (kind, args), = d.items()
    if kind not in DISTRIBUTIONS:
        raise r.error(key, f"unknown distribution {kind!r}; choose one of {', '.join(DISTRIBUTIONS)}")
    if not isinstance(args, list) or not args:
        raise r.error(key, f"{kind} needs a non-empty list, got {args!r}")
    if kind == "choice":
        if bounds is not None:
            raise r.error(key, "bounds apply to uniform, normal, loguniform and integers, not to choice")
        for v in args:
            _check_value(name, v, controller, key, r, scale=scale)
        return Distribution(kind, tuple(args))
    named = [a for a in args if isinstance(a, str)]
    if named and named == [STATION_KEEPING_LIMIT]:
        if name != f"scenario.{CURRENT_SPEED}" or kind not in ("uniform", "loguniform"):
            raise r.error(key, f"{kind} = {args!r}: the only named bound is \"{STATION_KEEPING_LIMIT}\", as the high "
                               f"end of a uniform or loguniform scenario.{CURRENT_SPEED}")
        if len(args) != 2 or not isinstance(args[1], str):
            raise r.error(key, f"{kind} = {args!r}: give [low, \"{STATION_KEEPING_LIMIT}\"], the limit as the high end")
        low = args[0]
        if not _is_real(low) or not math.isfinite(low) or low < 0 or (kind == "loguniform" and low <= 0):
            raise r.error(key, f"{kind} = {args!r}: the low end must be a finite speed "
                               + ("> 0 (uniform in the logarithm)" if kind == "loguniform" else ">= 0"))
        return Distribution(kind, tuple(args), bounds)
    if len(args) != 2 or not all(_is_real(a) and math.isfinite(a) for a in args):
        what = {"uniform": "[low, high]", "normal": "[mean, std]", "loguniform": "[low, high]",
                "integers": "[low, high]"}[kind]
        raise r.error(key, f"{kind} needs two finite numbers {what}, got {args!r}")
    a, b = args
    if kind in ("uniform", "integers", "loguniform") and a > b:
        raise r.error(key, f"{kind} = {args!r}: low > high")
    if kind == "loguniform" and a <= 0:
        raise r.error(key, f"loguniform = {args!r}: needs low > 0 (it is uniform in the logarithm)")
    if kind == "normal" and b < 0:
        raise r.error(key, f"normal = {args!r}: the standard deviation must be >= 0")
    if kind == "integers" and not all(isinstance(x, int) for x in args):
        raise r.error(key, f"integers = {args!r}: the bounds must be whole numbers")
    if kind != "integers" and _is_integer_parameter(name, controller, r.vehicle):
        raise r.error(key, f"{name} takes whole numbers; use integers = [low, high] or choice = [...]")
    if bounds is not None and kind in ("uniform", "loguniform", "integers") and (bounds[1] < a or bounds[0] > b):
        raise r.error(key, f"bounds = {list(bounds)} exclude all of {kind} = {args!r}")
    if name.partition(".")[0] == "controller" and kind != "integers":
        # a scalar draw sets every channel; check that this parameter accepts a number at all
        _check_value(name, float(a), controller, key, r)
    return Distribution(kind, (a, b), None if bounds is None else tuple(float(x) for x in bounds))


def _resolve_named_bounds(dists: dict, v, scenario_fields: dict, r, controller: str = "") -> dict:
    """Replace `STATION_KEEPING_LIMIT` by the nominal vehicle's station-keeping limit (m/s) in
    the base scenario's current direction, at the pose its loop holds (with the tether's static
    pull when the scenario has the tether): a position loop's set point, a velocity loop's start
    (it holds nu = 0 where it starts: the pose the cases' holding verdicts use too)."""
    key = f"scenario.{CURRENT_SPEED}"
    d = dists.get(key)
    if d is None or not any(isinstance(a, str) for a in d.args):
        return dists
    from rovlab.sim.holding import station_keeping_limit
    from rovlab.sim.scenario import Scenario

    sc = Scenario(**{k: (tuple(x) if isinstance(x, list) else x) for k, x in scenario_fields.items()
                     if k in _scenario_fields()})
    if sc.tether and sc.tether_model == "fit":
        from rovlab.sim.tether import with_tether

        v = with_tether(v)  # the tether's static pull (boat overhead) is part of what is held
    from rovlab.presets import PRESETS

    pose = np.asarray(sc.eta_ref, float)
    if controller in PRESETS and PRESETS[controller].loop != "position":
        pose = np.zeros(6) if sc.x0 is None else np.asarray(sc.x0, float)[6:12]
    lim = station_keeping_limit(v, sc.current[1], sc.current[2], heading=float(pose[5]), depth=float(pose[2])).speed
    if not lim > d.args[0]:
        raise r.error(_key("monte_carlo", key), f"the station-keeping limit of {v.name} in this current's direction "
                                                f"is {lim:.3g} m/s, not above the low end {d.args[0]!r}")
    out = dict(dists)
    out[key] = Distribution(d.kind, (d.args[0], float(lim)), d.bounds)
    return out


def _read_monte_carlo(data, controller: str, r: _Reader) -> tuple[dict, int, int]:
    if not isinstance(data, dict):
        raise r.error("monte_carlo", "must be a table with n, seed and parameter = {distribution}")
    data = dict(data)
    n, seed = data.pop("n", None), data.pop("seed", 0)
    if n is None:
        raise r.error("monte_carlo.n", "missing; give the number of samples, e.g. n = 20")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise r.error("monte_carlo.n", f"must be a whole number >= 1, got {n!r}")
    if n > MAX_CASES:
        raise r.error("monte_carlo.n", f"{n} samples is more than the {MAX_CASES} a sweep allows")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise r.error("monte_carlo.seed", f"must be a whole number >= 0, got {seed!r}")
    # a distribution is a table of lists ({uniform = [..]}); a table of tables is a dotted key
    flat = _flatten(data, "monte_carlo", r, leaf=lambda v: not any(isinstance(x, dict) for x in v.values()))
    if not flat:
        raise r.error("monte_carlo", "no parameters to sample; add e.g. "
                                     "\"vehicle.added_mass\" = {uniform = [0.8, 1.2]}")
    out = {}
    for name, d in flat.items():
        _check_parameter_name(name, controller, "monte_carlo", r)
        out[name] = _read_distribution(name, d, controller, r)
    return out, n, seed


def _resolve(base: Path, p: str) -> Path:
    q = Path(p).expanduser()
    return q if q.is_absolute() else base / q


def _read_vehicle(entry, r: _Reader) -> tuple[str, str, str, str]:
    from rovlab.model.vehicle import Vehicle
    from rovlab.vehicles.spec import resolve_vehicle_path, shipped_vehicles

    if entry is not None and not isinstance(entry, str):
        raise r.error("vehicle", f"must be a file path or a shipped vehicle's name (a string), got {entry!r}")
    if entry is None:
        path = resolve_vehicle_path(None)
    elif entry in shipped_vehicles() and not _resolve(r.path.parent, entry).exists():
        path = resolve_vehicle_path(entry)
    else:
        path = _resolve(r.path.parent, entry)
    try:
        # the full model check here, so a bad vehicle file stops the sweep before any worker starts
        v = Vehicle.from_file(path)
        text = Path(v.source).read_text(encoding="utf-8")
    except RovlabError as exc:
        raise r.error("vehicle", str(exc)) from None
    except OSError as exc:
        raise r.error("vehicle", f"cannot read {path}: {exc.strerror or exc}") from None
    r.n_channels = v.channels.n
    r.vehicle = v
    return str(path), text, v.sha256, v.name


def _read_scenario(entry, overrides, controller_dt, r: _Reader) -> dict:
    from rovlab.sim.scenario import PRESETS, load_scenario

    if not isinstance(entry, str) or (entry not in PRESETS and not Path(entry).suffix):
        raise r.error("scenario", f"{entry!r} is neither a preset ({', '.join(PRESETS)}) nor a .toml / .json "
                                  "scenario file")
    if not isinstance(overrides, dict):
        raise r.error("scenario_overrides", "must be a table of Scenario fields")
    fields = _scenario_fields()
    for k in overrides:
        if k not in fields and k not in _EXTRA_SCENARIO:
            raise r.error(f"scenario_overrides.{k}", f"unknown scenario field; Scenario fields are "
                                                     f"{', '.join(sorted(fields))}, and {' and '.join(_EXTRA_SCENARIO)}")
    over = dict(overrides)
    record = over.pop(RECORD_EVERY, None)
    if controller_dt is not None:
        if not _is_real(controller_dt) or not controller_dt > 0:
            raise r.error("controller_dt", f"must be a number > 0 (s), got {controller_dt!r}")
        if "controller_dt" in over and over["controller_dt"] != controller_dt:
            raise r.error("scenario_overrides.controller_dt",
                          f"{over['controller_dt']!r} contradicts controller_dt = {controller_dt!r}; give one")
        over["controller_dt"] = float(controller_dt)
    speed = over.pop(CURRENT_SPEED, None)
    where = entry if entry in PRESETS else str(_resolve(r.path.parent, entry))
    try:
        sc = load_scenario(where, **over)
        if speed is not None:
            sc = dataclasses.replace(sc, current=(speed, sc.current[1], sc.current[2]))
    except InputError as exc:
        key = "scenario_overrides" if over or speed is not None else "scenario"
        raise r.error(key, str(exc)) from None
    except (TypeError, ValueError) as exc:
        raise r.error("scenario_overrides", str(exc)) from None
    if record is not None:
        try:
            record_steps(record, sc.dt)
        except InputError as exc:
            raise r.error(f"scenario_overrides.{RECORD_EVERY}", str(exc)) from None
        record = float(record)
    r.base_scenario = sc
    r.record_every = record
    return _plain(sc.to_dict())


def load_sweep_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep spec file (TOML; the format is in ``docs/sweep.md``).

    Parameters
    ----------
    path : str or path-like
        The spec file.  Relative ``vehicle`` and ``scenario`` paths in it are relative to it.

    Returns
    -------
    SweepSpec

    Raises
    ------
    InputError
        The file is missing or not TOML, or a key is unknown, missing or has a bad value: an
        unknown parameter namespace or name (controller parameters are checked against
        `rovlab.presets.parameter_names`), an empty value list, both or neither of [grid] and
        [monte_carlo], a bad distribution, a bad vehicle or scenario.  The message starts with
        the file and names the key.
    """
    from rovlab.presets import CONTROLLERS, check_parameters

    from rovlab._validate import load_toml, read_input_bytes

    p = Path(path).expanduser()
    r = _Reader(p)
    try:
        # bounded: a huge or deeply nested file is refused before the parser recurses into it
        raw = load_toml(read_input_bytes(p).decode("utf-8"))
    except FileNotFoundError:
        raise r.error("", "sweep spec file does not exist") from None
    except IsADirectoryError:
        raise r.error("", "is a directory, not a sweep spec file") from None
    except InputError as exc:
        raise r.error("", str(exc)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise r.error("", f"cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise r.error("", f"not valid TOML: {exc}") from None
    for k in raw:
        if k not in _TOP_LEVEL:
            raise r.error(k, f"unknown key; a sweep spec has {', '.join(_TOP_LEVEL)}")

    controller = raw.get("controller")
    if controller is None:
        raise r.error("controller", f"missing; name the controller to sweep ({', '.join(CONTROLLERS)})")
    if controller not in CONTROLLERS:
        raise r.error("controller", f"{controller!r} is not a controller; choose one of {', '.join(CONTROLLERS)}")

    sweep = raw.get("sweep", {})
    if not isinstance(sweep, dict):
        raise r.error("sweep", "must be a table")
    for k in sweep:
        if k not in _SWEEP_KEYS:
            raise r.error(f"sweep.{k}", f"unknown key; [sweep] has {', '.join(_SWEEP_KEYS)}")
    oat = sweep.get("one_at_a_time", False)
    if not isinstance(oat, bool):
        raise r.error("sweep.one_at_a_time", f"must be true or false, got {oat!r}")

    # the vehicle and the scenario first: per-channel values are checked against the vehicle's
    # controlled DOFs, scenario values by building the base scenario with them
    vehicle_source, vehicle_text, sha, vehicle_name = _read_vehicle(raw.get("vehicle"), r)
    changes = raw.get("vehicle_changes", {})
    if not isinstance(changes, dict):
        raise r.error("vehicle_changes", "must be a table of vehicle-file fields (dotted paths) and values")
    changes = _flatten(changes, "vehicle_changes", r, leaf=lambda v: True) if changes else {}
    if changes:
        try:
            changed = r.vehicle.with_fields(changes)
        except RovlabError as exc:
            raise r.error("vehicle_changes", str(exc)) from None
        r.vehicle, r.n_channels, sha = changed, changed.channels.n, changed.sha256
    scenario_entry = raw.get("scenario", "station-keeping-step")
    scenario_fields = _read_scenario(scenario_entry, raw.get("scenario_overrides", {}),
                                     raw.get("controller_dt"), r)
    has_grid, has_mc = "grid" in raw, "monte_carlo" in raw
    if has_grid == has_mc:
        raise r.error("grid" if has_grid else "", "give exactly one of [grid] and [monte_carlo]"
                      + (" (both are present)" if has_grid else " (neither is present)"))
    grid, dists, n, seed = {}, {}, None, None
    if has_grid:
        grid = _read_grid(raw["grid"], controller, r)
        mode = "one_at_a_time" if oat else "grid"
        count = sum(map(len, grid.values())) if oat else math.prod(map(len, grid.values()))
        if count > MAX_CASES:
            raise r.error("grid", f"expands to {count} cases, more than the {MAX_CASES} a sweep allows")
    else:
        if oat:
            raise r.error("sweep.one_at_a_time", "applies to [grid] only, not to [monte_carlo]")
        dists, n, seed = _read_monte_carlo(raw["monte_carlo"], controller, r)
        dists = _resolve_named_bounds(dists, r.vehicle, scenario_fields, r, controller)
        mode = "monte_carlo"

    names = list(grid or dists)
    if mode != "one_at_a_time":  # one at a time, no case sets two of them
        _check_overlaps(names, "grid" if has_grid else "monte_carlo", r)

    fixed = raw.get("controller_params", {})
    if not isinstance(fixed, dict):
        raise r.error("controller_params", "must be a table of design parameters")
    for k, v in fixed.items():
        try:
            check_parameters(controller, {k: _plain(v)}, r.n_channels)
        except InputError as exc:
            raise r.error(f"controller_params.{k}", str(exc)) from None
    # one at a time, a swept parameter's [controller_params] value is its base: the value it
    # keeps while the others vary; a grid or Monte Carlo has no such base
    clash = [k for k in fixed if f"controller.{k}" in (grid or dists)]
    if clash and mode != "one_at_a_time":
        raise r.error(f"controller_params.{clash[0]}", "is also swept; give it in one place (or sweep "
                      "one at a time, where [controller_params] holds the base values)")
    # the parameters in one spelling (quoted or dotted keys alike), so that re-spelling a key
    # does not make a sweep folder refuse to resume
    entries = dict(raw)
    if has_grid:
        entries["grid"] = {k: list(v) for k, v in grid.items()}
    else:
        entries["monte_carlo"] = {"n": n, "seed": seed, **{k: d.to_dict() for k, d in dists.items()}}
    spec = SweepSpec(
        source=str(p), controller=controller, scenario=scenario_entry, scenario_fields=scenario_fields,
        vehicle=raw.get("vehicle"), vehicle_source=vehicle_source, vehicle_text=vehicle_text,
        vehicle_sha256=sha, mode=mode, grid=grid, distributions=dists, n=n, seed=seed,
        vehicle_name=vehicle_name, controller_params=_plain(dict(fixed)), record_every=r.record_every,
        vehicle_changes=_plain(changes),
        # TOML dates have no JSON form; their text is what identifies them
        entries=json.loads(json.dumps(_plain(entries), default=str)),
    )
    _check_cases(spec, r)
    return spec


def check_cases(spec: SweepSpec, *, available: int | None = None) -> None:
    """Check every case of ``spec`` before anything runs (`load_sweep_spec` does).

    * each design parameter's values, drawn ones included, against the kind and range its
      family's design accepts (`rovlab.presets.check_parameters`), and ``umin`` < ``umax``
      where a case sets both;
    * each case's scenario, built as the case builds it (`SweepSpec.case_scenario`);
    * each perturbation factor (a finite number > 0);
    * each case's record interval (``record_every``, s) against its step: a whole multiple of
      ``dt`` (`record_steps`);
    * the memory of each distinct run (`rovlab.sim.simulate.check_size`: every step is recorded,
      or one every ``record_every`` seconds) and of the client's summary of all cases (`CLIENT_BYTES_PER_CASE` each), against the
      memory available here (or ``available`` bytes);
    * the integration step of each distinct (added mass, damping, dt) against the fastest mode
      of the perturbed vehicle (`rovlab.sim.simulate.check_step`).

    Raises
    ------
    InputError
        ``FILE: SECTION."KEY": case cNNNN: value V: why``, for the first case that fails.
    """
    _check_cases(spec, _Reader(Path(spec.source)), available=available)


def _check_cases(spec: SweepSpec, r: _Reader, *, available: int | None = None) -> None:
    from rovlab._validate import available_memory, check_memory
    from rovlab.model.vehicle import Vehicle
    from rovlab.presets import check_parameters
    from rovlab.sim.simulate import check_size, check_step
    from rovlab.vehicles.spec import parse_vehicle

    section = "monte_carlo" if spec.mode == "monte_carlo" else "grid"
    n_cases = spec.n_cases()
    if available is None:
        available = available_memory()
    check_memory(n_cases * CLIENT_BYTES_PER_CASE,
                 f"{r.path}: the summary of {n_cases:,} cases (about {CLIENT_BYTES_PER_CASE // 1024} KiB each "
                 "in the client)", "run fewer cases (smaller lists or a smaller monte_carlo.n), or split the sweep "
                 "into several specs", available=available)
    if r.vehicle is None or r.base_scenario is None:  # check_cases called on a spec object
        vs, vsha = parse_vehicle(spec.vehicle_text, spec.vehicle_source)
        r.vehicle = Vehicle.from_spec(vs, vsha, spec.vehicle_source)
        if spec.vehicle_changes:
            r.vehicle = r.vehicle.with_fields(spec.vehicle_changes)
        r.n_channels = r.vehicle.channels.n
        r.base_scenario = spec.base_scenario()
    base = r.base_scenario
    cases = spec.cases()
    fixed = {k: v for k, v in spec.controller_params.items()}
    seen_values: dict = {name: set() for name in spec.parameters}
    seen_scen, seen_limits = {}, set()
    step_combos: dict = {}
    for case in cases:
        params = case.params
        # each value once (drawn values are checked here, the listed ones were when read)
        for name, v in params.items():
            tag = json.dumps(v, sort_keys=True, default=str)
            if tag in seen_values[name]:
                continue
            seen_values[name].add(tag)
            # scenario values are checked with the case's whole scenario, below
            # (a drawn vehicle-file field, not: a vehicle per draw would cost seconds on a large
            # campaign; its distribution's ends were checked when read, and a draw the file's
            # rules refuse fails its own case with the field named)
            field = name.startswith("vehicle.") and name.partition(".")[2] not in VEHICLE_FACTORS
            if spec.mode == "monte_carlo" and not name.startswith("scenario.") and not field:
                _check_value(name, v, spec.controller, _key(section, name), r, case.case_id)
        ctrl = {**fixed, **{k.partition(".")[2]: v for k, v in params.items() if k.startswith("controller.")}}
        if "umin" in ctrl and "umax" in ctrl:
            tag = json.dumps([ctrl["umin"], ctrl["umax"]], default=str)
            if tag not in seen_limits:
                seen_limits.add(tag)
                try:
                    check_parameters(spec.controller, {"umin": ctrl["umin"], "umax": ctrl["umax"]}, r.n_channels)
                except InputError as exc:
                    keys = [k for k in ("controller.umin", "controller.umax") if k in params] or ["controller.umin"]
                    raise r.error(_key(section, keys[0]), f"case {case.case_id}: {exc}") from None
        # the case's scenario as it will be built, once per distinct combination of its values
        scen = {k: v for k, v in params.items() if k.startswith("scenario.")}
        tag = json.dumps(scen, sort_keys=True, default=str)
        seen = seen_scen.get(tag)
        if seen is None:
            keys = ", ".join(f"{k} = {_plain(v)!r}" for k, v in scen.items())
            where = _key(section, next(iter(scen))) if scen else "scenario"
            try:
                sc = spec.case_scenario(params, base)
            except InputError as exc:
                raise r.error(where, f"case {case.case_id} ({keys}): {exc}") from None
            except (TypeError, ValueError) as exc:
                raise r.error(where, f"case {case.case_id} ({keys}): {exc}") from None
            # the record interval against the case's own step (a swept dt, a swept interval)
            try:
                k = spec.case_record_steps(params, sc)
            except InputError as exc:
                swept = f"scenario.{RECORD_EVERY}" in params
                at = _key(section, f"scenario.{RECORD_EVERY}") if swept else f"scenario_overrides.{RECORD_EVERY}"
                raise r.error(at, f"case {case.case_id}" + (f" ({keys})" if keys else "") + f": {exc}") from None
            seen = seen_scen[tag] = (sc, k)
        sc = seen[0]
        factors = (params.get("vehicle.added_mass", 1.0), params.get("vehicle.damping", 1.0))
        step_combos.setdefault((factors, sc.dt), case.case_id)
    # sizes and steps: on the vehicle the cases run on
    vehicle = r.vehicle
    sized = set()
    for tag, (sc, k) in seen_scen.items():
        shape = (sc.n_steps, sc.n_samples, sc.substeps, bool(sc.tether), k)
        if shape in sized:
            continue
        sized.add(shape)
        try:
            check_size(vehicle, sc, k, available=available, suggest_record=False)
        except InputError as exc:
            scen = json.loads(tag)
            where = _key(section, next(iter(scen))) if scen else "scenario"
            first = next(c.case_id for c in cases if json.dumps({k: v for k, v in c.params.items()
                                                                 if k.startswith("scenario.")},
                                                                sort_keys=True, default=str) == tag)
            kept = ("each case keeps every step of its run (record fewer with record_every = S in "
                    "[scenario_overrides]: seconds, a whole multiple of dt)" if k == 1 else
                    f"each case keeps one sample every {k} steps of its run (record_every)")
            raise r.error(where, f"case {first}: {exc}; {kept}") from None
    combos = list(step_combos.items())
    if len(combos) > MAX_STEP_CHECKS:
        a = min(f[0] for (f, _), _ in combos)
        d = max(f[1] for (f, _), _ in combos)
        dt = max(h for (_, h), _ in combos)
        combos = [(((a, d), dt), "(the extreme of all cases)")]
    for ((a, d), dt), case_id in combos:
        v = vehicle if (a, d) == (1.0, 1.0) else vehicle.perturbed(added_mass=a, damping=d)
        try:
            check_step(v, dt)
        except InputError as exc:
            what = f"vehicle.added_mass = {a!r}, vehicle.damping = {d!r}, scenario.dt = {dt!r}"
            key = next((_key(section, k) for k in ("vehicle.added_mass", "vehicle.damping", "scenario.dt")
                        if k in spec.parameters), "scenario")
            raise r.error(key, f"case {case_id} ({what}): {exc}") from None
