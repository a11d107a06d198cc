"""The vehicle file: a TOML description of an open-frame ROV, validated into a `VehicleSpec`.

The format is documented in ``docs/vehicle-file.md``.  Validation is strict (unknown keys are
errors) so that a typo never silently falls back to a default.  Every physical check that can be
made from the file alone is made here, with the offending field named; the derived quantities
(mass matrix, thruster configuration matrix) are computed by `rovlab.model`.
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from rovlab._validate import load_toml, read_input_bytes
from rovlab.errors import InputError, VehicleFileError

SCHEMA_VERSION = 1

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec6 = Annotated[list[float], Field(min_length=6, max_length=6)]
Positive = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]


class _Strict(BaseModel):
    # strict: TOML types its values, so "12.0" or true where a number belongs is a mistake
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, strict=True)


class Environment(_Strict):
    water_density: Positive = 1024.0
    gravity: Positive = 9.81


class Inertia(_Strict):
    """Moments and products of inertia about the centre of gravity (kg m^2)."""

    Ixx: Positive
    Iyy: Positive
    Izz: Positive
    Ixy: float = 0.0
    Ixz: float = 0.0
    Iyz: float = 0.0
    #: "integral": Ixy = ∫ x y dm, so the tensor holds -Ixy off the diagonal (Fossen 2021 eq 3.32).
    #: "tensor": the values are the tensor's off-diagonal entries as they stand.
    products: Literal["integral", "tensor"] = "integral"

    def tensor(self) -> np.ndarray:
        s = -1.0 if self.products == "integral" else 1.0
        return np.array(
            [
                [self.Ixx, s * self.Ixy, s * self.Ixz],
                [s * self.Ixy, self.Iyy, s * self.Iyz],
                [s * self.Ixz, s * self.Iyz, self.Izz],
            ]
        )


class RigidBody(_Strict):
    mass: Positive
    inertia: Inertia
    r_G: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    r_B: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    weight: Positive | None = None
    buoyancy: Positive
    #: |W - B| may exceed 10 % of W only if the file says so (a deliberately heavy vehicle).
    allow_buoyancy_mismatch: bool = False

    @field_validator("inertia")
    @classmethod
    def _inertia_pd(cls, v: Inertia) -> Inertia:
        eig = np.linalg.eigvalsh(v.tensor())
        if eig.min() <= 0:
            raise ValueError(
                f"inertia tensor is not positive definite (eigenvalues {np.round(eig, 6).tolist()}); "
                "check the signs of the products of inertia and the 'products' convention"
            )
        return v


class CylinderSpec(_Strict):
    name: str
    diameter: Positive
    length: Positive
    axis: Literal["x", "y", "z"]
    #: the centre, or one centre per copy when count > 1 (needed for strip_theory_about = "body_origin")
    position: Vec3 | list[Vec3] = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    count: Annotated[int, Field(ge=1)] = 1
    coefficient: Positive = 1.0

    @model_validator(mode="after")
    def _copies(self) -> "CylinderSpec":
        if self.position and isinstance(self.position[0], list) and len(self.position) != self.count:
            raise ValueError(f"{len(self.position)} positions for count = {self.count}")
        return self


class AddedMass(_Strict):
    """Added mass: diagonal, full 6x6, or strip theory from cylindrical components."""

    model: Literal["diagonal", "matrix", "strip_theory"]
    #: "magnitude": values are |X_udot|, ...; the model applies the SNAME sign (X_udot < 0).
    #: "sname": values are the signed derivatives (X_udot, ...), normally negative.
    sign: Literal["magnitude", "sname"] = "magnitude"
    diagonal: Vec6 | None = None
    matrix: Annotated[list[Vec6], Field(min_length=6, max_length=6)] | None = None
    components: list[CylinderSpec] | None = None
    strip_theory_about: Literal["component_centre", "body_origin"] = "component_centre"

    @model_validator(mode="after")
    def _one_source(self) -> "AddedMass":
        need = {"diagonal": "diagonal", "matrix": "matrix", "strip_theory": "components"}[self.model]
        if not getattr(self, need):
            raise ValueError(f"model = '{self.model}' needs a non-empty field '{need}'")
        diag = self.diagonal if self.model == "diagonal" else (
            [self.matrix[i][i] for i in range(6)] if self.model == "matrix" else None)
        if diag is not None:
            # added mass on the diagonal is never negative (Fossen 2021 sec 6.3): a wrong sign is
            # a mistake in the file, not physics, whatever the total mass matrix then does
            wrong = [i for i, a in enumerate(diag) if (a < 0 if self.sign == "magnitude" else a > 0)]
            if wrong:
                what = "magnitudes must be >= 0" if self.sign == "magnitude" else \
                    "SNAME derivatives (X_udot, ...) must be <= 0"
                raise ValueError(f"{self.model}: entries {wrong} have the wrong sign: with sign = "
                                 f"'{self.sign}' the {what}")
        if self.components:
            names = [c.name for c in self.components]
            if len(set(names)) != len(names) or not all(n.strip() for n in names):
                raise ValueError(f"components: names must be non-empty and unique, got {names}")
        return self


class Damping(_Strict):
    """Diagonal linear and quadratic damping (Fossen 2021 eq 6.66-6.67)."""

    sign: Literal["magnitude", "sname"] = "magnitude"
    linear: Vec6 = Field(default_factory=lambda: [0.0] * 6)
    quadratic: Vec6 = Field(default_factory=lambda: [0.0] * 6)


class DcMotor(_Strict):
    """Propeller + DC motor thruster (paper 001 eq 29-38)."""

    J_m: Positive
    K_m: Positive
    R_m: Positive
    K_v: NonNeg = 0.0
    V_max: Positive = 48.0
    K_Td_forward: Positive = 0.0022
    K_Td_reverse: Positive = 0.0012
    K_Qd_forward: Positive = 0.00022
    K_Qd_reverse: Positive = 0.00012


class VoltageGain(_Strict):
    voltage: list[float]
    gain: list[float]

    @model_validator(mode="after")
    def _table(self) -> "VoltageGain":
        if len(self.voltage) != len(self.gain) or len(self.voltage) < 1:
            raise ValueError("voltage and gain must be lists of the same non-zero length")
        if any(b <= a for a, b in zip(self.voltage, self.voltage[1:])):
            raise ValueError("voltage must be strictly increasing")
        if any(g <= 0 for g in self.gain) or any(v < 0 for v in self.voltage):
            raise ValueError("gains must be > 0 and voltages >= 0")
        return self


class ThrusterModel(_Strict):
    """Thrust dynamics shared by all thrusters (one model type per vehicle)."""

    type: Literal["static", "first_order", "dc_motor"] = "first_order"
    time_constant: Positive = 0.2
    gain: Positive = 0.97
    operating_voltage: Positive = 40.0
    voltage_gain: VoltageGain | None = None
    dc_motor: DcMotor | None = None

    @model_validator(mode="after")
    def _motor(self) -> "ThrusterModel":
        if self.type == "dc_motor" and self.dc_motor is None:
            raise ValueError("type = 'dc_motor' needs a [thruster_model.dc_motor] table")
        return self


class Thruster(_Strict):
    #: used in signal names (f_T1, T1_cmd): letters, digits, '_' and '-' only
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$")]
    position: Vec3
    direction: Vec3
    max_thrust: Positive
    #: reverse thrust limit; defaults to max_thrust
    max_reverse_thrust: Positive | None = None

    @field_validator("direction")
    @classmethod
    def _nonzero(cls, v: list[float]) -> list[float]:
        n = math.sqrt(sum(c * c for c in v))
        if n < 1e-9:
            raise ValueError("thruster direction has zero length")
        return v


class Tether(_Strict):
    length: Positive = 300.0
    weight_per_length: Positive = 1.0
    diameter: Positive = 0.014
    youngs_modulus: Positive = 200e9
    density: Positive = 662.2
    EA: Positive | None = None
    attachment: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    rov_depth: Positive = 100.0
    initial_force_guess: Vec3 = Field(default_factory=lambda: [4.0, 5.0, 180.0])

    @model_validator(mode="after")
    def _reach(self) -> "Tether":
        if self.rov_depth >= self.length:
            raise ValueError(f"rov_depth = {self.rov_depth} m but the cable is only {self.length} m long: "
                             "the tether cannot reach the vehicle")
        return self


_DOF_NAMES = ("x", "y", "z", "phi", "theta", "psi")


class Control(_Strict):
    """Which DOFs the vehicle controls (default: derived from the thrusters, `rovlab.signals`)."""

    #: pose names, e.g. ["x", "y", "z", "psi"]; each must be reachable by the thrusters
    dofs: Annotated[list[Literal["x", "y", "z", "phi", "theta", "psi"]], Field(min_length=1, max_length=6)]

    @field_validator("dofs")
    @classmethod
    def _unique(cls, v: list) -> list:
        if len(set(v)) != len(v):
            raise ValueError(f"each DOF at most once, got {v}")
        return v


class Allocation(_Strict):
    """How commanded generalised forces become thrust demands (`rovlab.model.allocation`)."""

    #: "qp": least squares within the thrust limits (daqp); "clip": pseudo-inverse, then each
    #: thruster clipped at its limit (what a vehicle without an allocator does)
    method: Literal["qp", "clip"] = "qp"
    #: weights of the residual per generalised force X Y Z K M N (> 0); default all 1, for which
    #: the unconstrained solution is the Moore-Penrose pseudo-inverse
    weights: Vec6 | None = None

    @field_validator("weights")
    @classmethod
    def _positive(cls, v):
        if v is not None and any(w <= 0 for w in v):
            raise ValueError(f"weights must be > 0, got {v}")
        return v


class VehicleSpec(_Strict):
    schema_version: int
    name: str
    description: str = ""
    environment: Environment = Field(default_factory=Environment)
    rigid_body: RigidBody
    added_mass: AddedMass
    damping: Damping
    thrusters: Annotated[list[Thruster], Field(min_length=1)]
    thruster_model: ThrusterModel = Field(default_factory=ThrusterModel)
    tether: Tether | None = None
    control: Control | None = None
    allocation: Allocation = Field(default_factory=Allocation)
    #: dotted field path -> "printed: <where>" | "reconstructed: <why>" | "assumed: <why>"
    provenance: dict[str, str] = Field(default_factory=dict)

    @field_validator("schema_version")
    @classmethod
    def _version(cls, v: int) -> int:
        if v != SCHEMA_VERSION:
            raise ValueError(f"unsupported schema_version {v}; this rovlab reads {SCHEMA_VERSION}")
        return v

    @model_validator(mode="after")
    def _physics(self) -> "VehicleSpec":
        rb = self.rigid_body
        mg = rb.mass * self.environment.gravity
        W = rb.weight if rb.weight is not None else mg
        if abs(W - mg) > 0.01 * mg:
            raise ValueError(
                f"rigid_body.weight = {W:.6g} N but mass * gravity = {mg:.6g} N: the mass matrix uses "
                "the mass and the restoring forces the weight, so they must agree (within 1 %)"
            )
        if abs(W - rb.buoyancy) > 0.1 * W and not rb.allow_buoyancy_mismatch:
            raise ValueError(
                f"rigid_body: |W - B| = {abs(W - rb.buoyancy):.4g} N exceeds 10 % of W = {W:.4g} N "
                f"(rigid_body.buoyancy = {rb.buoyancy:.6g} N, rigid_body.mass = {rb.mass:.6g} kg); check both "
                "(units: N, kg), or set rigid_body.allow_buoyancy_mismatch = true if that is intended"
            )
        names = [t.name for t in self.thrusters]
        if len(set(names)) != len(names):
            raise ValueError(f"thrusters: names must be unique, got {names}")
        for key, value in self.provenance.items():
            if not re.match(r"(printed|reconstructed|assumed):", value):
                raise ValueError(
                    f"provenance.{key}: must start with 'printed:', 'reconstructed:' or 'assumed:'"
                )
            if not _has_path(self, key):
                raise ValueError(f"provenance: '{key}' names no field of the vehicle file")
        return self

    @model_validator(mode="after")
    def _plausible(self) -> "VehicleSpec":
        """Properties no rigid body of this size has: a value off by orders of magnitude (a mass
        of 1e-3 kg typed for 1e3, inertia in g cm^2) would otherwise reach the model and fail
        far from its cause (`PLAUSIBILITY`)."""
        problems = _implausible(self)
        if problems:
            raise ValueError("; ".join(problems))
        return self

    @property
    def weight(self) -> float:
        rb = self.rigid_body
        return rb.weight if rb.weight is not None else rb.mass * self.environment.gravity

    @property
    def thruster_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)


#: the bounds of `VehicleSpec`'s plausibility check, generous for any open-frame vehicle (the
#: shipped and test vehicles have radii of gyration of 0.5-0.9 times their thrusters' distance
#: from the CG and a thrust-to-weight ratio of 0.25-3.1): radius of gyration over that distance,
#: total thrust over weight in air, and the slack of the triangle inequality of the principal
#: moments of inertia (I1 + I2 >= I3 holds for every rigid body)
PLAUSIBILITY = {"gyration_radius": 10.0, "thrust_to_weight": 100.0, "triangle_tolerance": 0.01}


def _implausible(spec: "VehicleSpec") -> list[str]:
    """What makes ``spec`` physically meaningless, in words naming the fields (empty if nothing)."""
    rb = spec.rigid_body
    out = []
    I = np.linalg.eigvalsh(rb.inertia.tensor())
    if I[0] + I[1] < (1.0 - PLAUSIBILITY["triangle_tolerance"]) * I[2]:
        out.append(f"rigid_body.inertia: the principal moments {np.round(I, 6).tolist()} kg m^2 break the "
                   "triangle inequality (I1 + I2 >= I3 for every rigid body); check the values and their units")
    rG = np.asarray(rb.r_G, float)
    reach = max(float(np.linalg.norm(np.asarray(t.position, float) - rG)) for t in spec.thrusters)
    if reach > 1e-3:
        k = np.sqrt(I / rb.mass)
        worst = int(np.argmax(k))
        if k[worst] > PLAUSIBILITY["gyration_radius"] * reach:
            out.append(f"rigid_body.mass = {rb.mass:g} kg with principal moments of inertia up to "
                       f"{I[worst]:.4g} kg m^2 is a radius of gyration of {k[worst]:.3g} m, {k[worst] / reach:.0f} "
                       f"times the {reach:.3g} m from the centre of gravity to the farthest thruster: no rigid body "
                       "of that size is built so; "
                       "check the mass and the inertia (units: kg, kg m^2)")
    thrust = sum(t.max_thrust for t in spec.thrusters)
    ratio = thrust / spec.weight
    if ratio > PLAUSIBILITY["thrust_to_weight"]:
        out.append(f"thrust-to-weight ratio {ratio:.3g}: the thrusters' {thrust:.4g} N (thrusters.max_thrust) against "
                   f"a weight of {spec.weight:.4g} N (rigid_body.mass = {rb.mass:g} kg) would accelerate the vehicle "
                   f"at up to {thrust / rb.mass:.3g} m/s^2; check the mass and the thrust limits (units: kg, N)")
    return out


def _has_path(obj, dotted: str) -> bool:
    cur = obj
    for part in dotted.split("."):
        if isinstance(cur, list):
            if not part.isdigit() or int(part) >= len(cur):
                return False
            cur = cur[int(part)]
        elif isinstance(cur, BaseModel):
            if part not in type(cur).model_fields:
                return False
            cur = getattr(cur, part)
        else:
            return False
    return True


def _loc(loc: tuple) -> str:
    return ".".join(str(p) for p in loc if p not in ("function-after", "function-before"))


def parse_vehicle(text: str, path: str = "<string>") -> tuple[VehicleSpec, str]:
    """Parse and validate vehicle-file text; returns the spec and the SHA-256 of the text."""
    try:
        # bounded: a huge or deeply nested file is refused before the parser recurses into it
        data = load_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise VehicleFileError(path, [("", f"not valid TOML: {exc}")]) from None
    except InputError as exc:
        raise VehicleFileError(path, [("", str(exc))]) from None
    try:
        spec = VehicleSpec.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            msg = err["msg"].removeprefix("Value error, ")
            if err["type"] == "extra_forbidden":
                msg = "unknown key (check spelling; see docs/vehicle-file.md)"
            elif err["type"] == "missing":
                msg = "required field is missing"
            problems.append((_loc(err["loc"]), msg))
        raise VehicleFileError(path, problems) from None
    return spec, hashlib.sha256(text.encode()).hexdigest()


def with_fields(spec: VehicleSpec, changes: dict, source: str = "<spec>") -> tuple[VehicleSpec, str]:
    """``spec`` with some of its fields changed, validated again as a vehicle file would be.

    Parameters
    ----------
    spec : the vehicle file's spec
    changes : dotted field path -> new value, in the vehicle file's own spelling: a key per table
        and a whole-number index per list entry (``"tether.rov_depth"``,
        ``"thrusters.2.position.2"``, ``"damping.linear"``); a thruster may also be named by its
        ``name`` (``"thrusters.T3.position.2"``)
    source : the file the spec came from, for error messages

    Returns
    -------
    (VehicleSpec, sha256) : the changed spec and the SHA-256 of its canonical JSON (so two equal
        readings have one identity, and none is mistaken for the shipped file's)

    Raises
    ------
    VehicleFileError : a path naming no field, or a value the vehicle file's rules refuse
    """
    import json

    data = spec.model_dump(mode="python")
    for dotted, value in changes.items():
        parts = str(dotted).split(".")
        cur = data
        for k, part in enumerate(parts):
            last = k == len(parts) - 1
            if isinstance(cur, list):
                if not part.isdigit():
                    named = [i for i, e in enumerate(cur) if isinstance(e, dict) and e.get("name") == part]
                    if not named:
                        raise VehicleFileError(source, [(dotted, f"'{part}' is neither an index nor an entry's name")])
                    idx = named[0]
                else:
                    idx = int(part)
                if idx >= len(cur):
                    raise VehicleFileError(source, [(dotted, f"index {idx} beyond the {len(cur)} entries")])
                if last:
                    cur[idx] = value
                else:
                    cur = cur[idx]
            elif isinstance(cur, dict):
                if part not in cur:
                    raise VehicleFileError(source, [(dotted, "names no field of the vehicle file")])
                if last:
                    cur[part] = value
                else:
                    cur = cur[part]
            else:
                raise VehicleFileError(source, [(dotted, f"'{'.'.join(parts[:k])}' is a value, not a table")])
    try:
        new = VehicleSpec.model_validate(data)
    except ValidationError as exc:
        raise VehicleFileError(source, [(_loc(e["loc"]), e["msg"].removeprefix("Value error, "))
                                        for e in exc.errors()]) from None
    sha = hashlib.sha256(json.dumps(new.model_dump(mode="json"), sort_keys=True).encode()).hexdigest()
    return new, sha


DEFAULT_VEHICLE = "rrc_rov2"


def shipped_vehicles() -> tuple[str, ...]:
    """Names of the vehicle files shipped with rovlab (``rrc_rov2``, ``bluerov2_heavy``)."""
    d = resources.files("rovlab.vehicles") / "data"
    return tuple(sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml")))


def shipped_vehicle_path(name: str = DEFAULT_VEHICLE) -> Path:
    """Path of a vehicle file shipped with rovlab (``rrc_rov2`` is the RRC ROV II)."""
    if name not in shipped_vehicles():
        raise VehicleFileError(name, [("", f"no shipped vehicle of that name; shipped: "
                                           f"{', '.join(shipped_vehicles())}")])
    p = resources.files("rovlab.vehicles") / "data" / f"{name}.toml"
    return Path(str(p))


def resolve_vehicle_path(path: str | Path | None = None) -> Path:
    """A vehicle file path: ``None`` is the shipped RRC ROV II, a shipped name (``bluerov2_heavy``)
    is that file, anything else is a path (a file in the working folder wins over a name)."""
    if path is None:
        return shipped_vehicle_path()
    p = Path(path)
    if not p.exists() and not p.suffix and str(path) in shipped_vehicles():
        return shipped_vehicle_path(str(path))
    return p


def load_vehicle_spec(path: str | Path | None = None) -> tuple[VehicleSpec, str, str]:
    """Load a vehicle file or a shipped vehicle by name; ``None`` loads the shipped RRC ROV II.

    Returns
    -------
    spec, sha256, path
    """
    p = resolve_vehicle_path(path)
    if not p.exists():
        hint = (f"; shipped vehicles, usable by name: {', '.join(shipped_vehicles())}"
                if not p.suffix else "")
        raise VehicleFileError(str(p), [("", "file does not exist" + hint)])
    if p.is_dir():
        raise VehicleFileError(str(p), [("", "is a directory, not a vehicle file")])
    try:
        # universal newlines, as Path.read_text: the file's hash does not depend on its line ends
        text = read_input_bytes(p).decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
    except InputError as exc:
        raise VehicleFileError(str(p), [("", str(exc))]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise VehicleFileError(str(p), [("", f"cannot be read: {exc}")]) from None
    spec, sha = parse_vehicle(text, str(p))
    return spec, sha, str(p)
