"""`Vehicle`: a validated vehicle file turned into the stateless model xdot = f(t, x, u, d).

A vehicle is data plus shared components, never a new class per ROV (DESIGN.md).  It owns no
simulation state: the simulator owns x.  Every variant (another thruster model, a tether fit) is a
new immutable `Vehicle` made with `with_...` methods.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rovlab.errors import InputError, VehicleFileError
from rovlab.model.kernel import D_SIZE, KernelParams, actual_thrust, vehicle_rhs
from rovlab.model.allocation import ThrustAllocator
from rovlab.model.restoring import restoring_jacobian
from rovlab.model.rigid_body import rigid_body_mass_matrix
from rovlab.model.thrusters import MODEL_CODES, Allocation, configuration_matrix, voltage_gain
from rovlab.vehicles.spec import VehicleSpec, load_vehicle_spec

from rovlab.signals import ETA_NAMES, ETA_UNITS, NU_NAMES, NU_UNITS, Channels, controlled_dofs


#: translational added mass above this multiple of the displaced water's mass is refused
MAX_ADDED_MASS_RATIO = 100.0


def added_mass_matrix(spec: VehicleSpec) -> np.ndarray:
    """M_A (positive, as it enters M = M_RB + M_A) from the vehicle file's added-mass table."""
    am = spec.added_mass
    sgn = 1.0 if am.sign == "magnitude" else -1.0
    if am.model == "diagonal":
        return sgn * np.diag(np.asarray(am.diagonal, float))
    if am.model == "matrix":
        MA = sgn * np.asarray(am.matrix, float)
        if not np.allclose(MA, MA.T, rtol=1e-9, atol=1e-12 * max(1.0, np.abs(MA).max())):
            raise VehicleFileError(
                "<vehicle>", [("added_mass.matrix", "must be symmetric (Fossen 2021 eq 6.37)")]
            )
        return 0.5 * (MA + MA.T)
    from rovlab.model.strip_theory import CylinderComponent, strip_theory_added_mass

    comps = [CylinderComponent.from_spec(c) for c in am.components]
    from rovlab.model.strip_theory import StripTheoryError

    try:
        res = strip_theory_added_mass(comps, rho=spec.environment.water_density, about=am.strip_theory_about)
    except StripTheoryError as exc:
        raise VehicleFileError("<vehicle>", [("added_mass.components", str(exc))]) from None
    return np.asarray(res.M_A, float)


@dataclass(frozen=True, eq=False)
class Vehicle:
    """The 6-DOF nonlinear model of one ROV.

    Attributes
    ----------
    spec : the validated vehicle file
    sha256, source : provenance of the file
    M_RB, M_A, M : (6, 6) mass matrices (M = M_RB + M_A, Fossen 2021 eq 6.27)
    allocation : thruster configuration matrix, pseudo-inverse and limits
    allocator : the thrust allocation of the file's ``[allocation]`` (`ThrustAllocator`: least
        squares within the limits, or pseudo-inverse and clip)
    thruster_model : "static" | "first_order" | "dc_motor"
    params : the flat arrays the compiled kernel reads
    channels : the controlled DOFs (`rovlab.signals.controlled_dofs`: from the thruster matrix
        and the hydrostatics, or the file's ``[control] dofs``)
    """

    spec: VehicleSpec
    sha256: str
    source: str
    M_RB: np.ndarray
    M_A: np.ndarray
    M: np.ndarray
    allocation: Allocation
    thruster_model: str
    params: KernelParams
    channels: Channels
    allocator: ThrustAllocator
    tether_fit: object | None = None
    #: SHA-256 of the file this vehicle is a reading of (`with_fields`), "" for a file as loaded
    reading_of: str = ""

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_file(cls, path: str | Path | None = None, thruster_model: str | None = None) -> "Vehicle":
        """Load a vehicle file (``None``: the shipped RRC ROV II)."""
        spec, sha, src = load_vehicle_spec(path)
        try:
            return cls.from_spec(spec, sha, src, thruster_model)
        except VehicleFileError as exc:
            if exc.path == "<vehicle>":
                raise VehicleFileError(src, exc.problems) from None
            raise

    @classmethod
    def from_spec(cls, spec: VehicleSpec, sha256: str = "", source: str = "<spec>",
                  thruster_model: str | None = None) -> "Vehicle":
        rb = spec.rigid_body
        M_RB = rigid_body_mass_matrix(rb.mass, rb.inertia.tensor(), np.asarray(rb.r_G))
        try:
            M_A = added_mass_matrix(spec)
        except VehicleFileError as exc:
            raise VehicleFileError(source if exc.path == "<vehicle>" else exc.path, exc.problems) from None
        M = M_RB + M_A
        # a body's added mass is of the order of the water it displaces (0.05-1.4 times on the
        # shipped and test vehicles); far beyond, a mass or an added mass is off by orders
        displaced = float(rb.buoyancy) / spec.environment.gravity
        heavy = [i for i in range(3) if M_A[i, i] > MAX_ADDED_MASS_RATIO * displaced]
        if heavy:
            i = heavy[0]
            raise VehicleFileError(source, [(
                "added_mass", f"{M_A[i, i]:.4g} kg of added mass in {('surge', 'sway', 'heave')[i]} is "
                f"{M_A[i, i] / displaced:.3g} times the {displaced:.4g} kg of water the vehicle displaces "
                f"(rigid_body.buoyancy / g; its mass is {rb.mass:g} kg): more than {MAX_ADDED_MASS_RATIO:g} times is "
                "no open-frame vehicle; check rigid_body.mass, buoyancy and the added mass (units: kg)")])
        eig = np.linalg.eigvalsh(0.5 * (M + M.T))
        if eig.min() <= 0:
            raise VehicleFileError(source, [(
                "added_mass", f"total mass matrix M_RB + M_A is not positive definite "
                f"(smallest eigenvalue {eig.min():.4g}); check the added-mass signs ('sign' field)")])
        d = spec.damping
        sgn = 1.0 if d.sign == "magnitude" else -1.0
        Dl, Dq = sgn * np.asarray(d.linear, float), sgn * np.asarray(d.quadratic, float)
        for name, arr in (("linear", Dl), ("quadratic", Dq)):
            if (arr < 0).any():
                raise VehicleFileError(source, [(f"damping.{name}", "damping must dissipate energy: "
                                                 "magnitudes >= 0 (or SNAME derivatives <= 0)")])
        pos = np.array([t.position for t in spec.thrusters], float)
        dirs = np.array([t.direction for t in spec.thrusters], float)
        T = configuration_matrix(pos, dirs)
        f_max = np.array([t.max_thrust for t in spec.thrusters], float)
        f_min = -np.array([t.max_reverse_thrust or t.max_thrust for t in spec.thrusters], float)
        try:
            allocator = ThrustAllocator(T, f_min, f_max, weights=spec.allocation.weights,
                                        method=spec.allocation.method)
        except InputError as exc:
            raise VehicleFileError(source, [("allocation", str(exc))]) from None
        # the unconstrained allocation everything linear uses: the (weighted) pseudo-inverse
        alloc = Allocation(T, np.array(allocator.pseudo_inverse), int(np.linalg.matrix_rank(T)), f_max, f_min)

        tm = spec.thruster_model
        model = thruster_model or tm.type
        if model not in MODEL_CODES:
            raise VehicleFileError(source, [("thruster_model.type", f"unknown model '{model}'; "
                                             f"choose one of {sorted(MODEL_CODES)}")])
        if model == "dc_motor" and tm.dc_motor is None:
            raise VehicleFileError(source, [("thruster_model.dc_motor", "the dc_motor model needs "
                                             "its motor constants")])
        n = len(spec.thrusters)
        tp = np.zeros((n, 11))
        tp[:, 0] = tm.time_constant
        tp[:, 1] = cls._first_order_gain(spec)
        if tm.dc_motor is not None:
            m = tm.dc_motor
            tp[:, 2:11] = [m.J_m, m.K_m, m.R_m, m.K_v, m.K_Td_forward, m.K_Td_reverse,
                           m.K_Qd_forward, m.K_Qd_reverse, m.V_max]
        params = KernelParams(
            M=M, Minv=np.linalg.inv(M), W=float(spec.weight), B=float(rb.buoyancy),
            r_G=np.asarray(rb.r_G, float), r_B=np.asarray(rb.r_B, float), Dl=Dl, Dq=Dq,
            T=T, f_max=f_max, f_min=f_min, model=MODEL_CODES[model], tp=tp, tether_on=0,
            tC=np.zeros(3), tDx=np.zeros((3, 3)), tDy=np.zeros((3, 3)),
            r_att=np.asarray(spec.tether.attachment if spec.tether else [0, 0, 0], float),
        )
        # one memory layout for every vehicle, so that numba's cached machine code always fits
        params = params._replace(**{k: np.ascontiguousarray(v, dtype=float) for k, v in
                                    params._asdict().items() if isinstance(v, np.ndarray)})
        G = restoring_jacobian(params.W, params.B, np.zeros(6), params.r_G, params.r_B)
        try:
            channels = controlled_dofs(T, roll_pitch_stiffness=(G[3, 3], G[4, 4]),
                                       requested=None if spec.control is None else spec.control.dofs)
        except InputError as exc:
            field = "control.dofs" if spec.control is not None else "thrusters"
            raise VehicleFileError(source, [(field, str(exc))]) from None
        return cls(spec, sha256, source, M_RB, M_A, M, alloc, model, params, channels, allocator)

    @staticmethod
    def _first_order_gain(spec: VehicleSpec) -> float:
        """0.97 g_T(V_op) of paper 001 eq 39 (g_T = 1 without a voltage table)."""
        tm = spec.thruster_model
        g = 1.0
        if tm.voltage_gain is not None:
            g = voltage_gain(tm.voltage_gain.voltage, tm.voltage_gain.gain, tm.operating_voltage)
        return tm.gain * g

    def with_fields(self, changes: dict) -> "Vehicle":
        """The same vehicle file with some fields changed (`rovlab.vehicles.spec.with_fields`):
        another reading of a value the file reconstructs or assumes.

        The result remembers the file it derives from in ``reading_of`` (the studies treat a
        reading of the papers' vehicle as the papers' vehicle); a tether fit is not carried over
        (the tether may have changed: build it again with `rovlab.sim.tether.with_tether`).
        """
        from rovlab.vehicles.spec import with_fields

        spec, sha = with_fields(self.spec, changes, self.source)
        v = Vehicle.from_spec(spec, sha, f"{self.source} with {', '.join(f'{k} = {val!r}' for k, val in changes.items())}",
                              self.thruster_model)
        return dataclasses.replace(v, reading_of=self.reading_of or self.sha256)

    def with_thruster_model(self, model: str) -> "Vehicle":
        """The same vehicle with another thrust-dynamics model."""
        v = dataclasses.replace(Vehicle.from_spec(self.spec, self.sha256, self.source, model),
                                reading_of=self.reading_of)
        return v.with_tether_fit(self.tether_fit) if self.tether_fit is not None else v

    def with_tether_fit(self, fit) -> "Vehicle":
        """The same vehicle with the tether acting through a cubic fit (paper 001 eq 41-42)."""
        if fit is None:
            return dataclasses.replace(self, params=self.params._replace(tether_on=0), tether_fit=None)
        C, Dx, Dy = (np.ascontiguousarray(a, dtype=float) for a in fit.coefficients())
        p = self.params._replace(tether_on=1, tC=C, tDx=Dx, tDy=Dy)
        return dataclasses.replace(self, params=p, tether_fit=fit)

    def perturbed(self, *, added_mass: float = 1.0, damping: float = 1.0) -> "Vehicle":
        """Parametric uncertainty: the same vehicle with M_A and the damping scaled.

        ``added_mass`` multiplies the whole added-mass matrix (so C_A(nu) = m2c(M_A, nu) scales
        too), ``damping`` the linear and quadratic damping; the rigid body, restoring forces and
        thrusters are unchanged.  A controller designed on the nominal vehicle and simulated on
        this one sees the mismatch (paper 001 sec 8: "parametric uncertainty").
        """
        for name, k in (("added_mass", added_mass), ("damping", damping)):
            if not (np.isfinite(k) and k > 0):
                raise InputError(f"Vehicle.perturbed: {name} = {k!r} must be a finite factor > 0")
        M_A = self.M_A * added_mass
        M = self.M_RB + M_A
        p = self.params._replace(M=np.ascontiguousarray(M), Minv=np.ascontiguousarray(np.linalg.inv(M)),
                                 Dl=np.ascontiguousarray(self.params.Dl * damping),
                                 Dq=np.ascontiguousarray(self.params.Dq * damping))
        return dataclasses.replace(self, M_A=M_A, M=M, params=p)

    # ---------------------------------------------------------------- signals
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def thruster_names(self) -> tuple[str, ...]:
        return self.spec.thruster_names

    @property
    def n_thrusters(self) -> int:
        return len(self.spec.thrusters)

    @property
    def thruster_dc_gain(self) -> float:
        """Steady thrust per unit demand: 1 for static thrusters, the gain k of eq 39 otherwise
        (a dc_motor vehicle's first-order equivalent, as its linearisation uses)."""
        return 1.0 if self.thruster_model == "static" else float(self.params.tp[0, 1])

    @property
    def n_actuator_states(self) -> int:
        return 0 if self.thruster_model == "static" else self.n_thrusters

    @property
    def state_names(self) -> tuple[str, ...]:
        suffix = {"static": (), "first_order": "f_", "dc_motor": "Omega_"}[self.thruster_model]
        act = tuple(f"{suffix}{t}" for t in self.thruster_names) if suffix else ()
        return NU_NAMES + ETA_NAMES + act

    @property
    def state_units(self) -> tuple[str, ...]:
        unit = {"static": "", "first_order": "N", "dc_motor": "rad/s"}[self.thruster_model]
        return NU_UNITS + ETA_UNITS + (unit,) * self.n_actuator_states

    @property
    def n_states(self) -> int:
        return 12 + self.n_actuator_states

    # ---------------------------------------------------------------- model
    def f(self, t: float, x, u, d=None) -> np.ndarray:
        """State derivative f(t, x, u, d); u = thrust demands (N), d = `DIST_NAMES` (or None)."""
        x = np.ascontiguousarray(x, dtype=float)
        u = np.ascontiguousarray(u, dtype=float)
        dd = np.zeros(D_SIZE) if d is None else np.ascontiguousarray(d, dtype=float)
        for what, arr, size in (("x", x, self.n_states), ("u", u, self.n_thrusters), ("d", dd, D_SIZE)):
            if arr.shape != (size,):
                raise InputError(f"Vehicle.f: {what} has shape {arr.shape}, expected ({size},) "
                                 f"for {self.name} ({self.thruster_model} thrusters)")
        out = np.empty_like(x)
        vehicle_rhs(x, u, dd, self.params, out)
        return out

    def thrust(self, x, u) -> np.ndarray:
        """Thrusts delivered in state x for demands u (saturated)."""
        x = np.ascontiguousarray(x, dtype=float)
        u = np.ascontiguousarray(u, dtype=float)
        # the compiled function indexes both arrays without bounds checks
        for what, arr, size in (("x", x, self.n_states), ("u", u, self.n_thrusters)):
            if arr.shape != (size,):
                raise InputError(f"Vehicle.thrust: {what} has shape {arr.shape}, expected ({size},) "
                                 f"for {self.name} ({self.thruster_model} thrusters)")
        f = np.empty(self.n_thrusters)
        actual_thrust(x, u, self.params, f)
        return f

    def zero_state(self) -> np.ndarray:
        return np.zeros(self.n_states)

    def kinetic_energy(self, x) -> float:
        """Kinetic energy 1/2 nu^T M nu of rigid body plus added mass (Fossen 2021 eq 3.43)."""
        nu = np.asarray(x, float)[0:6]
        return 0.5 * float(nu @ self.M @ nu)

    def thrust_for_voltage(self, volts) -> np.ndarray:
        """Thrust demand equivalent to a drive voltage per thruster (open-loop experiments).

        First order (paper 001 eq 39): the steady thrust for voltage V is
        gain g_T(V) f_max V / V_op, so the demand is g_T(V) / g_T(V_op) f_max V / V_op.
        DC motor and static: the steady thrust of the motor model at V (eq 34, 38).
        """
        V = np.asarray(volts, float)
        tm = self.spec.thruster_model
        if self.thruster_model == "first_order":
            tab = tm.voltage_gain
            g = (lambda v: voltage_gain(tab.voltage, tab.gain, v)) if tab else (lambda v: 1.0)
            fmax, fmin = self.allocation.f_max, self.allocation.f_min
            return np.array([g(v) / g(tm.operating_voltage) * (fmax[i] if v >= 0 else -fmin[i]) * v
                             / tm.operating_voltage for i, v in enumerate(V)])
        if tm.dc_motor is None:
            raise VehicleFileError(self.source, [("thruster_model.dc_motor", "voltage inputs need the "
                                                  "motor constants")])
        from rovlab.model.thruster_curves import dc_motor_steady_thrust

        return np.array([dc_motor_steady_thrust(v, tm.dc_motor) for v in V])
