"""Closed-loop simulation: fixed-step RK4 of the nonlinear vehicle with a sampled-data controller.

The controller is sampled every ``controller_dt`` and its command held (zero-order hold) over the
RK4 steps in between; thrust demands are saturated at the thruster limits inside the model.  Two
paths share one compiled inner integrator (`integrate_hold`):

* a controller with ``kernel()`` runs fully compiled (`_run_compiled`), which is what makes a
  60 s, 100 Hz run take milliseconds;
* any other controller is called from Python once per sample.

Both produce the same numbers for the same controller (tested).  A run that produces NaN or inf,
or leaves the physical bounds (`BOUNDS`), stops with `SimulationDiverged` naming time and signal.

Memory.  The loop runs in blocks of samples (`CHUNK_STEPS` integration steps at most), with the
references, disturbances and noise of one block at a time, and keeps only the recorded steps:
every ``record_every``-th integration step (default 1: all of them) and the last one.  A run's
memory is therefore that of its record, estimated before anything is allocated by `check_size`
(``simulate`` calls it; the CLI calls it before the design), which refuses a record larger than
the machine can hold and names the options that shrink it.  A 1e7-step run with ``record_every =
1000`` needs a few MB.  What a coarser record changes in the metrics is in
`rovlab.metrics.performance`; the events (saturation, allocation and constraint counts) are
counted on every sample whatever is recorded.
"""

from __future__ import annotations

import dataclasses
import json
import weakref
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

import rovlab
from rovlab.errors import InputError, RovlabError, SimulationDiverged
from rovlab.control.kernels import controller_kernel_step
from rovlab.model.kernel import D_SIZE, actual_thrust, rk4_step, saturate, tether_wrench_log
from rovlab.signals import ETA_NAMES, ETA_UNITS, NU_NAMES, NU_UNITS, TAU_NAMES, TAU_UNITS
from rovlab.model.vehicle import Vehicle
from rovlab.sim.result import SignalGroup, SimResult
from rovlab.sim.scenario import Scenario
from rovlab.sim.tether import TetherSolverWrench

#: |u|,|v|,|w| (m/s), |p|,|q|,|r| (rad/s), |x|,|y|,|z| (m), |phi|,|theta| (rad; ZYX singular at 90°)
BOUNDS = np.array([20.0, 20.0, 20.0, 30.0, 30.0, 30.0, 1e5, 1e5, 1e5, 1.4835, 1.4835, 1e6])
#: integration steps the loop keeps in memory at once (one block of samples); 2^16 steps of a
#: 16-state vehicle are 8 MiB
CHUNK_STEPS = 2**16
#: the peak memory of a run and of writing its result, in multiples of the record itself: the
#: record, the copies its signal groups make, and one conversion (xarray, pandas, .mat) at a time
PEAK_FACTOR = 4


@njit(cache=True, inline="always")
def _check(x, bounds):
    """0 if x is finite and within bounds, else 1 + index of the first offending entry."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return i + 1
        if i < 12 and abs(x[i]) > bounds[i]:
            return i + 1
    return 0


@njit(cache=True, inline="always")
def integrate_hold(X, k0, cmd, d, p, h, nsub, bounds, work):
    """RK4 from X[k0] for nsub steps with cmd and d held; writes X[k0+1 .. k0+nsub].

    Returns 0, or encodes a divergence as (step index + 1) * 1000 + 1 + signal index.
    """
    K, xt = work[0:4], work[4]
    for s in range(nsub):
        k = k0 + s
        rk4_step(X[k], cmd, d, p, h, K, xt, X[k + 1])
        bad = _check(X[k + 1], bounds)
        if bad:
            return (k + 2) * 1000 + bad
    return 0


@njit(cache=True)
def _run_compiled(X, CMD, UC, NSAT, refs, dists, noise, m, s_base, nsub, h, p, code, mem, cpar,
                  tau_out, T_pinv, bounds):
    """The m samples of one block of the closed loop with compiled controller law ``code``.

    The block's arrays are indexed from its first sample, whose global index is ``s_base`` (the
    controller sees the global time); X[0] is the state at the block's start."""
    n = CMD.shape[1]
    nx = X.shape[1]
    work = np.empty((5, nx))
    y = np.empty(12)
    uc = np.empty(UC.shape[1])
    csat = np.empty(n)
    for s in range(m):
        k0 = s * nsub
        for i in range(12):
            y[i] = X[k0, i] + noise[s, i]
        controller_kernel_step(code, (s_base + s) * nsub * h, y, refs[s], mem, cpar, uc)
        for i in range(uc.shape[0]):
            UC[s, i] = uc[i]
        if tau_out:
            for i in range(n):
                acc = 0.0
                for j in range(6):
                    acc += T_pinv[i, j] * uc[j]
                CMD[s, i] = acc
        else:
            for i in range(n):
                CMD[s, i] = uc[i]
        NSAT[s] = saturate(CMD[s], p, csat)
        st = integrate_hold(X, k0, CMD[s], dists[s], p, h, nsub, bounds, work)
        if st != 0:
            return st
    return 0


@njit(cache=True)
def _thrust_log(X, CMDs, p, F):
    for k in range(X.shape[0]):
        actual_thrust(X[k], CMDs[k], p, F[k])


def _raise_diverged(code: int, scenario: Scenario, names, X, step0: int = 0):
    """``code`` from `integrate_hold`, its step counted in the block ``X`` that starts at global
    step ``step0``."""
    step, sig = divmod(code, 1000)
    t = (step0 + step - 1) * scenario.dt
    i = sig - 1
    value = float(X[step - 1, i])
    if not np.isfinite(value):
        reason = "not finite"
    elif i < 12:
        reason = f"beyond the physical bound |{names[i]}| <= {BOUNDS[i]:g}"
        if i in (9, 10):
            reason += " (ZYX Euler angles are singular at 90 deg)"
    else:
        reason = "not finite"
    raise SimulationDiverged(t, names[i], value, reason)


def infeasible_steps(controller) -> int:
    """Samples in which a constrained controller (the MPC) met infeasible constraints.

    Found on the controller or, through ``inner`` links, on the controller a wrapper or cascade
    runs (BodyFrameChannels -> Cascade -> DecentralizedMPC); 0 if none keeps count.
    """
    c, seen = controller, 0
    while c is not None and seen < 8:
        n = getattr(c, "infeasible_count_", None)
        if n is not None:
            return int(n)
        c, seen = getattr(c, "inner", None), seen + 1
    return 0


#: sizes of the parameter vector each compiled law needs (`rovlab.control.kernels.KERNEL_CODES`):
#: a callable of the vehicle and the parameters (a channel program says its sizes in its header),
#: so that a wrong-sized vector is refused before the loop runs (the compiled law reads its
#: parameters without bounds checks)
_KERNEL_PARAMS = {0: lambda v, p: v.n_thrusters, 1: lambda v, p: 32,
                  2: lambda v, p: 12 + int(p[10]) if p.size >= 12 else 12}
_KERNEL_MEMORY = {0: lambda p: 1, 1: lambda p: 6, 2: lambda p: int(p[11]) if p.size >= 12 else 0}


def check_sample_time(controller, controller_dt: float, where: str = "simulate") -> None:
    """Refuse an MPC designed for another sample time than the scenario's ``controller_dt``:
    its prediction and observer are discretised at its ``dt`` (Wang 2009 ch. 6), so run at
    another rate it is another, mistuned controller (measured: 0.26 m/s off a 0.3 m/s step)."""
    from rovlab.control.mpc.laguerre_mpc import LaguerreMPC

    todo, seen = [controller], set()
    while todo:
        c = todo.pop()
        if id(c) in seen:
            continue
        seen.add(id(c))
        if isinstance(c, LaguerreMPC):
            if abs(c.dt - controller_dt) > 1e-9 * max(c.dt, controller_dt):
                raise InputError(f"{where}: controller {getattr(controller, 'name', type(controller).__name__)!r} "
                                 f"is an MPC designed for a sample time of {c.dt:g} s, but the scenario samples "
                                 f"the controller every {controller_dt:g} s; design it with dt = {controller_dt:g} "
                                 "(design_controller(..., dt=)) or set the scenario's controller_dt")
            continue
        for name in ("inner", "outer"):
            if hasattr(c, name):
                todo.append(getattr(c, name))
        todo += list(getattr(c, "mpcs", ()))


def _check_kernel(controller, code, mem, cpar, vehicle, nuc) -> None:
    from rovlab.control.kernels import KERNEL_CODES, REF_MEMORY, REF_PARAMS, REFERENCE

    name = getattr(controller, "name", type(controller).__name__)
    law = code - REFERENCE if code >= REFERENCE else code
    if law not in _KERNEL_PARAMS:
        raise InputError(f"controller {name!r}: kernel code {code!r} is not one of {sorted(KERNEL_CODES.values())} "
                         f"(+ {REFERENCE} with a reference model)")
    extra_par, extra_mem = (REF_PARAMS, REF_MEMORY) if code >= REFERENCE else (0, 0)
    own = cpar[extra_par:]
    need = _KERNEL_PARAMS[law](vehicle, own) + extra_par
    if cpar.ndim != 1 or cpar.size != need or np.isnan(cpar).any():
        raise InputError(f"controller {name!r}: its compiled law needs {need} finite parameters for "
                         f"{vehicle.name} ({vehicle.n_thrusters} thrusters), got an array of shape {cpar.shape}"
                         + (" with NaN" if cpar.size == need else ""))
    need_mem = _KERNEL_MEMORY[law](own) + extra_mem
    if mem.ndim != 1 or mem.size < need_mem:
        raise InputError(f"controller {name!r}: its compiled law needs a memory of at least {need_mem} "
                         f"values, got an array of shape {mem.shape}")
    if law == 0 and nuc != vehicle.n_thrusters:
        raise InputError(f"controller {name!r}: thrust output for {vehicle.n_thrusters} thrusters expected")
    if law == 2 and int(own[2]) != (nuc if own[1] > 0.5 else int(own[0])):
        raise InputError(f"controller {name!r}: its compiled law gives {int(own[2])} outputs, the vehicle "
                         f"needs {nuc}")


def _record_every(value) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InputError(f"record_every = {value!r}: must be a whole number >= 1 (record every k-th "
                         "integration step; 1 records all of them)")
    return int(value)


def recorded_steps(n_steps: int, record_every: int = 1) -> np.ndarray:
    """The integration steps a run records: 0, k, 2k, ... and always the last, ``n_steps``."""
    k = _record_every(record_every)
    steps = np.arange(0, n_steps + 1, k, dtype=np.int64)
    return steps if steps[-1] == n_steps else np.append(steps, np.int64(n_steps))


@dataclass(frozen=True)
class SimulationSize:
    """What a run will hold in memory (`check_size`).

    Attributes
    ----------
    steps, samples : int
        Integration steps and controller samples of the scenario.
    record_every : int
        Integration steps per recorded sample.
    rows : int
        Recorded samples (``steps / record_every`` + 1, the last step always kept).
    signals : int
        Numbers per recorded sample: time, the state, thrust command and thrust per thruster, tau,
        the 12 references, tau_c (6) and, with a tether, its wrench (6).
    result_bytes : int
        rows x signals x 8.
    peak_bytes : int
        `PEAK_FACTOR` x result_bytes plus the loop's block buffers: what the run and writing its
        result may hold at once.
    """

    steps: int
    samples: int
    record_every: int
    rows: int
    signals: int
    result_bytes: int
    peak_bytes: int

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def simulation_size(vehicle: Vehicle, scenario: Scenario, record_every: int = 1) -> SimulationSize:
    """The memory `simulate` will need for ``scenario`` on ``vehicle`` (`SimulationSize`),
    computed from the sizes alone (nothing is allocated)."""
    k = _record_every(record_every)
    steps, samples, nsub = scenario.n_steps, scenario.n_samples, scenario.substeps
    rows = steps // k + 1 + (steps % k != 0)
    nx, n = vehicle.n_states, vehicle.n_thrusters
    # time, state, thrust command, thrust, tau, reference, tau_c (the largest command), tether
    signals = 1 + nx + 2 * n + 6 + 12 + 6 + (6 if scenario.tether else 0)
    block = max(1, min(samples, CHUNK_STEPS // nsub))
    # a block's state rows, commands, references, disturbances and noise
    buffers = 8 * (block * nsub * nx + block * (2 * n + 6 + 12 + D_SIZE + 12 + 1))
    result = 8 * rows * signals
    return SimulationSize(steps, samples, k, rows, signals, result, PEAK_FACTOR * result + buffers)


def check_size(vehicle: Vehicle, scenario: Scenario, record_every: int = 1, *,
               available: int | None = None, suggest_record: bool = True) -> SimulationSize:
    """Refuse, before anything is allocated, a run whose record would not fit in memory.

    The estimate (`simulation_size`) is compared with `rovlab._validate.MEMORY_SHARE` of the memory
    available to the process (``MemAvailable``, a container's limit, ``ulimit -v``;
    `rovlab._validate.available_memory`), or with ``available`` bytes when given.  `simulate`
    calls it first; the CLI calls it before designing the controller.

    ``suggest_record=False`` leaves ``record_every`` out of the advice (a caller that records
    every step, such as a sweep case).

    Returns
    -------
    SimulationSize

    Raises
    ------
    InputError
        The estimate and what to change: a shorter ``duration``, a longer ``dt`` or a coarser
        record (``record_every``, ``rovlab simulate --record-every``), with the coarsest record
        that would fit.
    """
    from rovlab._validate import MEMORY_SHARE, available_memory, check_memory

    size = simulation_size(vehicle, scenario, record_every)
    avail = available_memory() if available is None else int(available)
    fix = "shorten the duration (--duration) or lengthen the step dt (--dt)"
    if avail is not None and suggest_record:
        # the coarsest record that would fit, as the first thing to try
        per_row = PEAK_FACTOR * 8 * size.signals
        buffers = size.peak_bytes - PEAK_FACTOR * size.result_bytes
        rows = int((MEMORY_SHARE * avail - buffers) // per_row) - 1
        if rows >= 2:
            k = max(size.record_every + 1, -(-size.steps // rows))
            # the command line's --record-every is in seconds, a whole multiple of the step
            fix = (f"record fewer samples (record_every = {k} steps or more, --record-every {k * scenario.dt:g} "
                   "s), or " + fix)
    check_memory(
        size.peak_bytes,
        f"simulating {scenario.duration:g} s at dt = {scenario.dt:g} s ({size.steps:,} steps; {size.rows:,} "
        f"recorded (record_every = {size.record_every}) x {size.signals} signals x 8 bytes, x {PEAK_FACTOR} while "
        "the result is built and written)", fix, available=avail)
    return size


#: RK4 is stable for lambda dt within about 2.8 of the origin (2.785 on the real axis, 2.828 on
#: the imaginary); steps are refused beyond this, which leaves a margin
RK4_LIMIT = 2.5
_MODES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class FastestMode:
    """The fastest mode of a vehicle at rest (the eigenvalue of largest magnitude of the Jacobian
    of f at x = 0, u = 0, d = 0), what sets it and the longest step RK4 can integrate it with."""

    rate: float          # |lambda| (1/s)
    state: str           # the state the mode lives in most
    cause: str           # the vehicle-file properties that set it, in words
    max_dt: float        # RK4_LIMIT / rate


def fastest_mode(vehicle: Vehicle) -> FastestMode:
    """`FastestMode` of ``vehicle`` (central differences of `Vehicle.f`, cached per vehicle)."""
    m = _MODES.get(vehicle)
    if m is not None:
        return m
    nx = vehicle.n_states
    x0, u0 = vehicle.zero_state(), np.zeros(vehicle.n_thrusters)
    J = np.empty((nx, nx))
    for i in range(nx):
        e = np.zeros(nx)
        e[i] = 1e-6
        J[:, i] = (vehicle.f(0.0, x0 + e, u0) - vehicle.f(0.0, x0 - e, u0)) / 2e-6
    with np.errstate(all="ignore"):
        lam, vec = np.linalg.eig(J)
    if not np.isfinite(lam).all():
        k, rate = 0, np.inf
        state = vehicle.state_names[0]
    else:
        k = int(np.argmax(np.abs(lam)))
        rate = float(np.abs(lam[k]))
        state = vehicle.state_names[int(np.argmax(np.abs(vec[:, k])))]
    i = vehicle.state_names.index(state)
    dof = ("surge", "sway", "heave", "roll", "pitch", "yaw")[i % 6] if i < 12 else None
    if i < 3:
        cause = (f"the damping over the mass in {dof} (rigid_body.mass, added_mass, damping: "
                 f"M = {vehicle.M[i, i]:.3g} kg, linear damping {vehicle.params.Dl[i]:.3g} N s/m)")
    elif i < 6:
        cause = (f"the damping and the restoring stiffness over the inertia in {dof} (rigid_body.inertia, "
                 f"added_mass, damping, r_G / r_B: inertia with added inertia {vehicle.M[i, i]:.3g} kg m^2, "
                 f"linear damping {vehicle.params.Dl[i]:.3g} N m s/rad)")
    elif i < 12:
        cause = f"the restoring stiffness over the inertia in {dof} (rigid_body.inertia, r_G, r_B, buoyancy)"
    else:
        cause = (f"the thrusters' dynamics ({vehicle.thruster_model}: thruster_model.time_constant = "
                 f"{vehicle.spec.thruster_model.time_constant:g} s, or the dc_motor constants)")
    m = FastestMode(rate, state, cause, RK4_LIMIT / rate if rate > 0 else np.inf)
    _MODES[vehicle] = m
    return m


def check_step(vehicle: Vehicle, dt: float) -> FastestMode:
    """Refuse an integration step ``dt`` (s) that RK4 cannot integrate ``vehicle``'s fastest
    mode with (|lambda| dt > `RK4_LIMIT`): the run would blow up within a few steps, whatever
    the controller.  A vehicle whose file is off by orders of magnitude (a mass of 1e-3 kg with
    a full-size vehicle's damping or inertia) has modes of microseconds; the message names them.

    Raises
    ------
    InputError
        The mode, its time scale, what sets it, and the step that would resolve it.
    """
    m = fastest_mode(vehicle)
    if not np.isfinite(m.rate):
        raise InputError(f"{vehicle.name}: the model at rest is not finite; check the vehicle file's masses, "
                         "inertia and damping")
    if m.rate * dt > RK4_LIMIT:
        raise InputError(
            f"{vehicle.name}: its fastest mode (mostly in {m.state}) has a time scale of {1.0 / m.rate:.3g} s, set "
            f"by {m.cause}; RK4 at dt = {dt:g} s cannot follow it (|lambda| dt = {m.rate * dt:.3g} > {RK4_LIMIT:g}) "
            f"and the run would blow up: use dt <= {m.max_dt:.3g} s (--dt), or check those values in the "
            "vehicle file (is one off by orders of magnitude?)")
    return m


def _block_samples(ns: int, nsub: int, progress) -> int:
    """Samples per block of the loop: at most `CHUNK_STEPS` steps, and ten blocks or more when a
    progress callback wants to hear about the run."""
    m = max(1, min(ns, CHUNK_STEPS // nsub))
    if progress:
        m = min(m, max(1, -(-ns // 10)))
    return m


def simulate(vehicle: Vehicle, controller, scenario: Scenario, *,
             progress: Callable[[float], None] | None = None, compiled: bool | None = None,
             allocator=None, record_every: int = 1) -> SimResult:
    """Simulate ``controller`` on ``vehicle`` in ``scenario``.

    Parameters
    ----------
    vehicle : Vehicle (with a tether fit if ``scenario.tether``)
    controller : an object following `rovlab.control.base.Controller`
    scenario : Scenario
    progress : called with the completed fraction (0..1) a few times during the run
    compiled : force (True) or forbid (False) the compiled path; default: compiled when the
        controller offers ``kernel()`` and nothing needs Python per sample (a constrained
        allocation or the tether solver)
    allocator : the allocation of a controller that commands generalised forces (default
        ``vehicle.allocator``, from the vehicle file's ``[allocation]``).  Method ``"clip"``
        (pseudo-inverse, the thrusters saturating) runs compiled; ``"qp"`` solves the bounded
        least-squares problem each sample in Python (`rovlab.model.allocation`), and the samples in
        which the demand could not be met within the thrust limits are counted in the result.
    record_every : int, default 1
        Record every k-th **integration step** (of ``scenario.dt``), and always the last: 1 keeps
        every step (the run is then exactly as without the option); 1000 at dt = 0.01 s records
        every 10 s, so a 1e5 s run holds 10^4 samples instead of 10^7.  The loop itself still
        integrates every step and samples the controller at every ``controller_dt``; what is not
        recorded is not kept.  The signals at a recorded step are the state there and the command
        and reference held over it.  Recorded in the provenance (``record_every``,
        ``record_interval``).

    Returns
    -------
    SimResult with groups state, tau_c (if the controller commands forces), thrust_command,
    thrust, tau, reference (and tether with a tether), on the recorded steps.

    Raises
    ------
    InputError
        Bad arguments, or a record that does not fit in memory (`check_size`, before anything is
        allocated).
    SimulationDiverged
        NaN / inf or a physical bound (`BOUNDS`), with the time and the signal.
    """
    k_rec = _record_every(record_every)
    check_size(vehicle, scenario, k_rec)
    check_step(vehicle, scenario.dt)
    solver = None
    if scenario.tether and scenario.tether_model == "solver":
        if compiled:
            raise InputError("simulate: compiled=True is not possible with tether_model='solver' "
                             "(the catenary solver runs in Python); use tether_model='fit'")
        solver = TetherSolverWrench(vehicle)
        compiled = False  # scipy's root finder runs in Python, once per controller sample
    elif scenario.tether and vehicle.params.tether_on == 0:
        raise InputError("scenario.tether is on but the vehicle has no tether fit: use "
                         "rovlab.sim.tether.with_tether(vehicle), or tether_model='solver'")
    fit_on = scenario.tether and solver is None
    p = vehicle.params if fit_on else vehicle.params._replace(tether_on=0)
    ns, nsub, h = scenario.n_samples, scenario.substeps, scenario.dt
    nx, n = vehicle.n_states, vehicle.n_thrusters
    x0 = scenario.initial_state(nx)
    if controller.output_kind not in ("tau_c", "thrust"):
        raise InputError(f"controller {getattr(controller, 'name', '?')!r}: output_kind "
                         f"{controller.output_kind!r}; must be 'tau_c' or 'thrust'")
    tau_out = controller.output_kind == "tau_c"
    nuc = 6 if tau_out else n
    allocator = vehicle.allocator if allocator is None else allocator
    if tau_out and allocator.n != n:
        raise InputError(f"simulate: the allocator is for {allocator.n} thrusters, the vehicle has {n}")
    qp_alloc = tau_out and allocator.method == "qp"
    T_pinv = np.ascontiguousarray(allocator.pseudo_inverse if tau_out else vehicle.allocation.T_pinv)
    if compiled and qp_alloc:
        raise InputError("simulate: compiled=True is not possible with the 'qp' allocation (daqp runs in "
                         "Python); use an allocator with method='clip'")
    from rovlab.control.kernels import kernel_of

    check_sample_time(controller, scenario.controller_dt)
    kern = kernel_of(controller)
    if compiled and kern is None:
        raise InputError(f"simulate: compiled=True but controller {getattr(controller, 'name', '?')!r} has no "
                         "compiled law (rovlab.control.kernels)")
    use_kernel = (kern is not None and not qp_alloc) if compiled is None else compiled
    if use_kernel:
        code, mem, cpar = kern
        mem = np.array(mem, float)
        cpar = np.ascontiguousarray(cpar, dtype=float)
        _check_kernel(controller, int(code), mem, cpar, vehicle, nuc)
    controller.reset()

    # the record: the recorded steps and, at each, the state and what was held over it
    rec = recorded_steps(scenario.n_steps, k_rec)
    nrec = rec.size
    Xr = np.empty((nrec, nx))
    CMDr = np.empty((nrec, n))
    UCr = np.empty((nrec, nuc))
    REFr = np.empty((nrec, 12))
    DISr = np.empty((nrec, D_SIZE)) if scenario.tether else None
    # one block of the loop
    mb = _block_samples(ns, nsub, progress)
    X = np.empty((mb * nsub + 1, nx))
    X[0] = x0
    CMD = np.zeros((mb, n))
    UC = np.zeros((mb, nuc))
    NSAT = np.zeros(mb, dtype=np.int64)
    work = np.empty((5, nx))
    csat = np.empty(n)
    limited = nsat = 0
    first_sat = -1
    j = 0                                   # the next recorded sample to fill
    noise_blocks = scenario.noise_blocks(mb)
    for a in range(0, ns, mb):
        m = min(mb, ns - a)
        k_lo = a * nsub                      # the global step of X[0]
        refs = np.ascontiguousarray(scenario.references(x0, a, a + m))
        dists = np.ascontiguousarray(scenario.disturbances(a, a + m))
        noise = np.ascontiguousarray(next(noise_blocks))
        if use_kernel:
            st = _run_compiled(X, CMD, UC, NSAT, refs, dists, noise, m, a, nsub, h, p, int(code), mem,
                               cpar, tau_out, T_pinv, BOUNDS)
            if st:
                _raise_diverged(st, scenario, vehicle.state_names, X, k_lo)
        else:
            for s in range(m):
                k0 = s * nsub
                t0 = (k_lo + k0) * h
                if solver is not None:
                    # the solved tether wrench, held over the sample like the command
                    try:
                        dists[s, 5:11] += solver(X[k0], dists[s])
                    except RovlabError as exc:
                        raise type(exc)(f"at t = {t0:.4g} s: {exc}") from None
                y = X[k0, :12] + noise[s]
                uc = np.asarray(controller.step(t0, y, refs[s]), float).ravel()
                if uc.shape != (nuc,):
                    raise InputError(f"controller {controller.name!r} returned {uc.shape[0] if uc.ndim else 0} "
                                     f"values at t = {t0:.4g} s; its output_kind {controller.output_kind!r} "
                                     f"needs {nuc}")
                if not np.isfinite(uc).all():
                    raise SimulationDiverged(t0, f"{controller.name} output", float(uc[~np.isfinite(uc)][0]),
                                             "the controller returned a non-finite command")
                UC[s] = uc
                if qp_alloc:
                    f = allocator.allocate(uc)
                    # the fast path returns the pseudo-inverse itself; anything else met a limit
                    limited += int(not np.array_equal(f, T_pinv @ uc))
                    CMD[s] = f
                else:
                    CMD[s] = T_pinv @ uc if tau_out else uc
                NSAT[s] = saturate(CMD[s], p, csat)
                st = integrate_hold(X, k0, CMD[s], dists[s], p, h, nsub, BOUNDS, work)
                if st:
                    _raise_diverged(st, scenario, vehicle.state_names, X, k_lo)
        sat = NSAT[:m] > 0
        if first_sat < 0 and sat.any():
            first_sat = a + int(np.argmax(sat))
        nsat += int(sat.sum())
        # record the steps of this block: [k_lo, k_hi), with the sample held over each; the last
        # step of the run, which no later block starts with, with the last sample
        k_hi = k_lo + m * nsub + (1 if a + m == ns else 0)
        j1 = int(np.searchsorted(rec, k_hi, side="left"))
        if j1 > j:
            loc = rec[j:j1] - k_lo
            si = np.minimum(loc // nsub, m - 1)
            Xr[j:j1] = X[loc]
            CMDr[j:j1] = CMD[si]
            UCr[j:j1] = UC[si]
            REFr[j:j1] = refs[si]
            if DISr is not None:
                DISr[j:j1] = dists[si]
            j = j1
        X[0] = X[m * nsub]
        if progress:
            progress((a + m) / ns)
    assert j == nrec, (j, nrec)

    CMDr = np.clip(CMDr, vehicle.allocation.f_min, vehicle.allocation.f_max)
    F = np.empty((nrec, n))
    _thrust_log(Xr, np.ascontiguousarray(CMDr), p, F)
    time = rec * h
    tn = vehicle.thruster_names
    groups = {
        "state": SignalGroup("state", Xr, vehicle.state_names, vehicle.state_units),
        "thrust_command": SignalGroup("thrust_command", CMDr, tuple(f"{t}_cmd" for t in tn), ("N",) * n),
        "thrust": SignalGroup("thrust", F, tn, ("N",) * n),
        "tau": SignalGroup("tau", F @ vehicle.allocation.T.T, TAU_NAMES, TAU_UNITS),
        "reference": SignalGroup("reference", REFr, tuple(f"{s}_ref" for s in NU_NAMES + ETA_NAMES),
                                 NU_UNITS + ETA_UNITS),
    }
    if scenario.tether:
        W = np.empty((nrec, 6))
        if solver is None:
            tether_wrench_log(Xr, np.ascontiguousarray(DISr), p, W)
        else:
            W[:] = DISr[:, 5:11] - np.asarray(scenario.external_wrench, float)
        groups["tether"] = SignalGroup("tether", W, tuple(f"{n}_tether" for n in TAU_NAMES), TAU_UNITS)
    if tau_out:
        groups["tau_c"] = SignalGroup("tau_c", UCr, tuple(f"tau_c{i + 1}" for i in range(6)), TAU_UNITS)
    events = []
    if nsat:
        events.append(f"thrust saturated in {nsat} of {ns} samples "
                      f"(first at t = {first_sat * scenario.controller_dt:.3f} s)")
    if limited:
        events.append(f"allocation limited in {limited} of {ns} samples: the commanded generalised force could "
                      "not be met within the thrust limits (bounded least squares, rovlab.model.allocation)")
    n_inf = infeasible_steps(controller)
    if n_inf:
        events.append(f"controller constraints infeasible in {n_inf} block-samples (softened or clipped, "
                      "never violated at the actuator)")
    prov = {
        "rovlab_version": rovlab.__version__,
        "vehicle_name": vehicle.name,
        "vehicle_sha256": vehicle.sha256,
        "vehicle_source": vehicle.source,
        "thruster_model": vehicle.thruster_model,
        "controller": getattr(controller, "name", type(controller).__name__),
        "scenario": scenario.name,
        "dt": scenario.dt,
        "controller_dt": scenario.controller_dt,
        "seed": scenario.seed,
        "tether": scenario.tether_model if scenario.tether else "none",
        "compiled_loop": int(bool(use_kernel)),
        "allocation": allocator.method if tau_out else "none (thrust commands)",
        "allocation_limited_samples": limited,
        "controller_infeasible_steps": n_inf,
        # counted on every controller sample, whatever is recorded
        "controller_samples": ns,
        "saturated_samples": nsat,
        "record_every": k_rec,
        "record_interval": k_rec * h,
        # everything needed to rerun it: the scenario's fields as JSON
        "scenario_json": json.dumps(scenario.to_dict(), sort_keys=True),
    }
    return SimResult(time=time, groups=groups, provenance=prov, events=tuple(events))
