"""`Scenario`: everything about a simulation run that is not the vehicle or the controller.

References, current, tether (boat drift), external wrench, measurement noise, initial state,
duration and time steps.  A scenario is immutable; `references()` and `disturbances()` sample it
at the controller instants so that the compiled loop only reads arrays.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from rovlab.errors import InputError
from rovlab.model.current import current_velocity_ned
from rovlab.model.kernel import D_SIZE


@dataclass(frozen=True)
class Scenario:
    """One simulation set-up.

    Parameters
    ----------
    duration : s
    dt : integration step (s), fixed-step RK4
    controller_dt : controller sample time (s), a whole multiple of dt; the command is held (ZOH)
    eta_ref : (6,) pose set point [x y z phi theta psi] (m, rad) applied from ``t_step``
    nu_ref : (6,) body-velocity reference (default zero: station keeping)
    t_step : s, time at which the set point is applied (before it, the reference is eta_ref0)
    eta_ref0 : (6,) set point before t_step (default: the initial pose)
    current : (speed m/s, angle of attack rad, sideslip rad), constant in NED
    tether : if True the vehicle's tether acts
    tether_model : "fit" (the cubic fit, paper 001 eq 41-42, inside the compiled model; the vehicle
        needs a fit, see `rovlab.sim.with_tether`) or "solver" (the catenary solved at every
        controller sample, Python loop)
    boat_drift : (dx, dy) m, the boat's final drift, reached linearly over ``drift_time``
    drift_time : s (0: the drift is there from the start)
    external_wrench : (6,) constant body wrench [X Y Z K M N]
    noise_std : (12,) standard deviations of the measurement noise on [nu; eta]
    seed : noise seed (numpy Generator)
    x0 : initial state (default zero; actuator states appended as zeros if shorter)
    """

    duration: float = 60.0
    dt: float = 0.01
    controller_dt: float = 0.01
    eta_ref: tuple = (0.0,) * 6
    nu_ref: tuple = (0.0,) * 6
    t_step: float = 0.0
    eta_ref0: tuple | None = None
    current: tuple = (0.0, 0.0, 0.0)
    tether: bool = False
    tether_model: str = "fit"
    boat_drift: tuple = (0.0, 0.0)
    drift_time: float = 1.0
    external_wrench: tuple = (0.0,) * 6
    noise_std: tuple = (0.0,) * 12
    seed: int = 0
    x0: tuple | None = None
    name: str = "custom"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        def bad(f, m):
            raise InputError(f"scenario.{f}: {m}")

        def number(f):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(v):
                bad(f, f"needs a finite number, got {v!r}")

        for f_ in ("duration", "dt", "controller_dt", "t_step", "drift_time"):
            number(f_)
        if not (self.duration > 0):
            bad("duration", f"must be > 0 s, got {self.duration}")
        if not (self.dt > 0):
            bad("dt", f"must be > 0 s, got {self.dt}")
        if self.drift_time < 0:
            bad("drift_time", f"must be >= 0 s, got {self.drift_time}")
        if not isinstance(self.tether, (bool, np.bool_)):
            bad("tether", f"must be true or false, got {self.tether!r}")
        if not isinstance(self.name, str):
            bad("name", f"must be a string, got {self.name!r}")
        if not isinstance(self.meta, dict):
            bad("meta", f"must be a table (dict), got {self.meta!r}")
        for f_ in ("x0", "eta_ref0"):
            v = getattr(self, f_)
            if v is None:
                continue
            try:
                a = np.asarray(v, float)
            except (TypeError, ValueError):
                bad(f_, f"needs numbers, got {v!r}")
            if a.ndim != 1 or not np.isfinite(a).all():
                bad(f_, f"needs a list of finite numbers, got {v!r}")
            if f_ == "eta_ref0" and a.shape != (6,):
                bad(f_, f"needs 6 numbers (x y z phi theta psi), got {len(a)}")
            if f_ == "x0" and a.size < 1:
                bad(f_, "needs the leading states [nu; eta ...] (missing ones start at zero)")
        ratio = self.controller_dt / self.dt
        if self.controller_dt < self.dt or abs(ratio - round(ratio)) > 1e-9:
            bad("controller_dt", f"{self.controller_dt} s must be a whole multiple of dt = {self.dt} s")
        samples = self.duration / self.controller_dt
        if samples < 1 - 1e-9 or abs(samples - round(samples)) > 1e-6 * max(1.0, samples):
            bad("duration", f"{self.duration} s must be a whole (non-zero) multiple of the controller "
                            f"sample time {self.controller_dt} s")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            bad("seed", f"must be a whole number >= 0, got {self.seed!r}")
        for f_, n in (("eta_ref", 6), ("nu_ref", 6), ("external_wrench", 6), ("noise_std", 12),
                      ("current", 3), ("boat_drift", 2)):
            v = np.asarray(getattr(self, f_), float)
            if v.shape != (n,) or not np.isfinite(v).all():
                bad(f_, f"needs {n} finite numbers, got {getattr(self, f_)!r}")
        if (np.asarray(self.noise_std) < 0).any():
            bad("noise_std", "standard deviations must be >= 0")
        if self.tether_model not in ("fit", "solver"):
            bad("tether_model", f"{self.tether_model!r}; choose 'fit' or 'solver'")
        if self.current[0] < 0:
            bad("current", "speed must be >= 0 (turn the direction with attack and sideslip)")

    def to_dict(self) -> dict:
        """The scenario's fields as plain JSON-ready values."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    @property
    def substeps(self) -> int:
        return int(round(self.controller_dt / self.dt))

    @property
    def n_samples(self) -> int:
        return int(round(self.duration / self.controller_dt))

    @property
    def n_steps(self) -> int:
        return self.n_samples * self.substeps

    def sample_times(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """The controller instants of samples ``start .. stop - 1`` (default all)."""
        stop = self.n_samples if stop is None else stop
        return np.arange(start, stop) * self.controller_dt

    def initial_state(self, n_states: int) -> np.ndarray:
        x = np.zeros(n_states)
        if self.x0 is not None:
            x0 = np.asarray(self.x0, float)
            if x0.size > n_states:
                raise InputError(f"scenario.x0: {x0.size} values for a {n_states}-state vehicle")
            x[: x0.size] = x0
        return x

    def references(self, x0: np.ndarray, start: int = 0, stop: int | None = None) -> np.ndarray:
        """(n, 12) references [nu_ref; eta_ref] at the controller instants of samples ``start ..
        stop - 1`` (default all: n = n_samples); the simulator takes them a block at a time."""
        t = self.sample_times(start, stop)
        before = np.asarray(self.eta_ref0 if self.eta_ref0 is not None else x0[6:12], float)
        R = np.empty((t.size, 12))
        R[:, 0:6] = np.asarray(self.nu_ref, float)
        R[:, 6:12] = np.where((t >= self.t_step)[:, None], np.asarray(self.eta_ref, float), before)
        return R

    def disturbances(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """(n, 11) disturbance vectors [v_c^n; boat dx, dy; external wrench] at samples ``start ..
        stop - 1`` (default all)."""
        t = self.sample_times(start, stop)
        D = np.zeros((t.size, D_SIZE))
        D[:, 0:3] = current_velocity_ned(*self.current)
        # drift_time = 0: the boat is already at its drifted position at t = 0
        ramp = np.ones_like(t) if self.drift_time <= 0 else np.clip(t / self.drift_time, 0.0, 1.0)
        D[:, 3] = ramp * self.boat_drift[0]
        D[:, 4] = ramp * self.boat_drift[1]
        D[:, 5:11] = np.asarray(self.external_wrench, float)
        return D

    def noise(self) -> np.ndarray:
        """(n_samples, 12) seeded measurement noise (`noise_blocks` in one block)."""
        return next(self.noise_blocks(self.n_samples))

    def noise_blocks(self, block: int):
        """The seeded measurement noise of `noise`, ``block`` samples at a time (the last block
        shorter): the draws are made in sample order from ``numpy.random.default_rng(seed)``, so
        the blocks joined are exactly `noise`, whatever ``block`` is."""
        rng = np.random.default_rng(self.seed)
        std = np.asarray(self.noise_std, float)
        for a in range(0, self.n_samples, max(1, int(block))):
            yield rng.standard_normal((min(block, self.n_samples - a), 12)) * std


def station_keeping_step(eta_ref=(1.0, 1.0, 0.5, 0.0, 0.0, 0.5), duration=60.0, **kw) -> Scenario:
    """The default closed-loop scenario: a pose step from rest at t = 0."""
    return Scenario(duration=duration, eta_ref=tuple(eta_ref), name="station-keeping-step", **kw)


#: named scenarios of `rovlab simulate --scenario NAME` (fields over the Scenario defaults)
PRESETS = {
    # paper 001 / 000 position command from rest
    "station-keeping-step": {"eta_ref": (1.0, 1.0, 0.5, 0.0, 0.0, 0.5)},
    # paper 000's robust study: the same step under a current at 45 deg attack and sideslip.  With
    # the drag-test damping (1029.5 N s/m in sway and heave) 0.1 m/s already takes ~73 N of the
    # 96 N the inclined thrusters can give sideways; 0.5 m/s would exceed it (no controller can hold)
    "current": {"eta_ref": (1.0, 1.0, 0.5, 0.0, 0.0, 0.5),
                "current": (0.1, float(np.radians(45.0)), float(np.radians(45.0)))},
    # paper 001's tether disturbance: hold the pose while the boat drifts 20 m in 20 s
    "tether-drift": {"eta_ref": (1.0, 1.0, 0.5, 0.0, 0.0, 0.5), "tether": True,
                     "boat_drift": (20.0, 0.0), "drift_time": 20.0},
}


def _read_scenario_file(path) -> dict:
    from pathlib import Path

    from rovlab._validate import load_json, load_toml, read_input_bytes

    path = Path(path)
    kind = "JSON" if path.suffix.lower() == ".json" else "TOML"
    try:
        # bounded: a huge or deeply nested file is refused before it is parsed
        text = read_input_bytes(path).decode("utf-8")
        data = load_json(text) if kind == "JSON" else load_toml(text)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the scenario file ({exc.strerror or exc})") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a valid {kind} scenario file: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: a scenario file holds a table of Scenario fields")
    return data


def load_scenario(name_or_path: str, **overrides) -> Scenario:
    """A scenario by preset name (`PRESETS`) or from a TOML / JSON file of Scenario fields.

    ``overrides`` (fields, None values ignored) are applied on top.  Errors name the file and
    the field.  A file holds `Scenario` fields as they are, in SI units and radians: ``current =
    [speed, attack, sideslip]`` takes its angles in radians (only the command line's
    ``--current`` takes degrees), and a field left out takes the `Scenario` default (``eta_ref``
    zero, i.e. hold the start pose).
    """
    import dataclasses as _dc

    known = {f.name for f in _dc.fields(Scenario)}
    if name_or_path in PRESETS:
        base, where = dict(PRESETS[name_or_path]), f"scenario {name_or_path!r}"
        base.setdefault("name", name_or_path)
    else:
        from pathlib import Path

        if not Path(name_or_path).suffix:
            raise InputError(f"scenario {name_or_path!r} is neither a preset ({', '.join(PRESETS)}) "
                             "nor a .toml / .json file")
        base, where = _read_scenario_file(name_or_path), str(name_or_path)
        base.setdefault("name", Path(name_or_path).stem)
    unknown = sorted(set(base) - known)
    if unknown:
        raise InputError(f"{where}: unknown field(s) {unknown}; Scenario fields are {sorted(known)}")
    base.update({k: v for k, v in overrides.items() if v is not None})
    base = {k: (tuple(v) if isinstance(v, list) else v) for k, v in base.items()}
    try:
        return Scenario(**base)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except (TypeError, ValueError, ArithmeticError) as exc:
        raise InputError(f"{where}: {exc}") from None
