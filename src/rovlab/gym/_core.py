"""The tasks of `rovlab.gym` for N environments at once, on one `rovlab.sim.batch.BatchPlant`.

The single environments are this core with N = 1 and the vector environments with N =
``num_envs``: both run the same code, so environment i of a vector environment reset with seed s
is, step for step, a single environment reset with seed s + i.  Nothing here imports gymnasium.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rovlab.errors import InputError, RovlabError
from rovlab.model.current import current_velocity_ned
from rovlab.sim.distributions import Randomization, parse_randomization, scenario_fields
from rovlab.signals import dof_index

#: tasks and their defaults, documented in docs/gym.md
TASKS = ("station_keeping", "tracking")
ACTIONS = ("thrust", "tau")

#: the default control period (s): 20 Hz, one RK4 step per period (`substeps` = 1); measured on
#: 2 cores it keeps the 1024-vehicle vector environment above 5e5 steps/s (docs/gym.md)
CONTROL_DT = 0.05
EPISODE_SECONDS = 30.0
#: what the entries of ``setpoint_range`` offset: the pose DOFs a set point moves
SETPOINT_NAMES = ("x", "y", "z", "psi")
#: half-widths of the uniform set-point draw about the start pose: x, y, z (m, NED), psi (rad)
SETPOINT_RANGE = (1.0, 1.0, 0.5, math.pi / 4)
MAX_DISTANCE = 3.0
MAX_TILT = math.radians(60.0)
REWARD_WEIGHTS = {"position": 1.0, "heading": 1.0, "velocity": 0.0, "effort": 0.1}
#: directions of the station-keeping limit table (current_fraction)
LIMIT_DIRECTIONS = 16
TRACKING_RADIUS = 2.0
TRACKING_SPEED_FRACTION = 0.5


def default_randomization(task: str, tether: bool) -> dict:
    """The scenario draws a task makes unless the caller's ``randomize`` replaces them."""
    out = {"scenario.current_fraction": ("uniform", 0.0, 0.5 if task == "station_keeping" else 0.25),
           "scenario.current_direction": ("uniform", -math.pi, math.pi)}
    if tether:
        out.update({"scenario.boat_drift": ("uniform", 0.0, 20.0),
                    "scenario.boat_drift_direction": ("uniform", -math.pi, math.pi),
                    "scenario.drift_time": 20.0})
    return out


_LIMITS: dict = {}


def current_limit_table(vehicle) -> np.ndarray:
    """(LIMIT_DIRECTIONS,) the station-keeping limit (m/s) of a horizontal current flowing toward
    each of LIMIT_DIRECTIONS evenly spaced directions relative to the vehicle's heading
    (`rovlab.sim.holding.station_keeping_limit`, without the tether); cached per vehicle file."""
    key = (vehicle.sha256, vehicle.thruster_model, vehicle.source if not vehicle.sha256 else "")
    if key not in _LIMITS:
        from rovlab.sim.holding import station_keeping_limit

        v = vehicle.with_tether_fit(None) if vehicle.tether_fit is not None else vehicle
        ang = 2 * np.pi * np.arange(LIMIT_DIRECTIONS) / LIMIT_DIRECTIONS
        _LIMITS[key] = np.array([station_keeping_limit(v, 0.0, float(a)).speed for a in ang])
    return _LIMITS[key]


def _limit_at(table: np.ndarray, relative: float) -> float:
    n = table.size
    x = (relative % (2 * np.pi)) / (2 * np.pi) * n
    k = int(math.floor(x)) % n
    w = x - math.floor(x)
    return float((1 - w) * table[k] + w * table[(k + 1) % n])


def _number(name, v, *, low=None, strict=False, where="rovlab.gym"):
    shown = v.item() if isinstance(v, np.generic) else v  # 2.0, not np.float64(2.0), in a message
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v):
        raise InputError(f"{where}: {name} = {shown!r}: needs a finite number")
    if low is not None and (v <= low if strict else v < low):
        raise InputError(f"{where}: {name} = {shown!r}: must be {'>' if strict else '>='} {low:g}")
    return float(v)


def load_vehicle(vehicle, where="rovlab.gym"):
    """None (the shipped RRC ROV II), a shipped name or a path, or a Vehicle."""
    from rovlab.model.vehicle import Vehicle

    if vehicle is None or isinstance(vehicle, (str, Path)):
        try:
            return Vehicle.from_file(vehicle)
        except RovlabError as exc:
            raise InputError(f"{where}: vehicle = {vehicle!r}: {exc}") from None
    if isinstance(vehicle, Vehicle):
        return vehicle
    raise InputError(f"{where}: vehicle = {vehicle!r}: give None (the RRC ROV II), a vehicle file's path or "
                     "shipped name, or a rovlab Vehicle")


class Core:
    """N environments of one task (module docstring).  The constructor checks every argument and
    names the one that is wrong (InputError)."""

    def __init__(self, num_envs: int, task: str, *, vehicle=None, action: str = "thrust",
                 control_dt: float = CONTROL_DT, substeps: int = 1, episode_seconds: float = EPISODE_SECONDS,
                 setpoint_range=SETPOINT_RANGE, start_heading_range: float = math.pi,
                 max_distance: float = MAX_DISTANCE, max_tilt: float = MAX_TILT, tether: bool = False,
                 randomize: dict | None = None, reward_weights: dict | None = None,
                 radius: float = TRACKING_RADIUS, speed: float | None = None,
                 speed_fraction: float = TRACKING_SPEED_FRACTION, vehicle_pool: int | None = None,
                 pool_seed: int = 0, where: str = "rovlab.gym"):
        from rovlab.sim.batch import BatchPlant
        from rovlab.sim.scenario import Scenario
        from rovlab.sim.simulate import BOUNDS, check_step

        self.where = where
        if task not in TASKS:
            raise InputError(f"{where}: task = {task!r}; choose one of {', '.join(TASKS)}")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise InputError(f"{where}: num_envs = {num_envs!r}: needs a whole number >= 1")
        if action not in ACTIONS:
            raise InputError(f"{where}: action = {action!r}; choose 'thrust' (thrust demands, N) or 'tau' "
                             "(generalised forces of the controlled DOFs, N and N m)")
        self.task, self.N, self.action = task, int(num_envs), action
        self.control_dt = _number("control_dt", control_dt, low=0.0, strict=True, where=where)
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
            raise InputError(f"{where}: substeps = {substeps!r}: needs a whole number >= 1 (RK4 steps per control period)")
        self.substeps = int(substeps)
        self.dt = self.control_dt / self.substeps
        self.episode_seconds = _number("episode_seconds", episode_seconds, low=0.0, strict=True, where=where)
        self.max_steps = int(round(self.episode_seconds / self.control_dt))
        if self.max_steps < 1 or abs(self.max_steps * self.control_dt - self.episode_seconds) > 1e-9 * max(
                1.0, self.episode_seconds):
            raise InputError(f"{where}: episode_seconds = {episode_seconds!r}: needs a whole (non-zero) number of "
                             f"control periods of {self.control_dt:g} s")
        self.max_distance = _number("max_distance", max_distance, low=0.0, strict=True, where=where)
        self.max_tilt = _number("max_tilt", max_tilt, low=0.0, strict=True, where=where)
        if self.max_tilt > BOUNDS[9]:
            raise InputError(f"{where}: max_tilt = {self.max_tilt!r} rad: at most {BOUNDS[9]:.4g} rad (85 deg; ZYX Euler "
                             "angles are singular at 90 deg)")
        self.heading_range = _number("start_heading_range", start_heading_range, low=0.0, where=where)
        sr = np.asarray(setpoint_range, float) if isinstance(setpoint_range, (list, tuple, np.ndarray)) else None
        if sr is None or sr.shape != (4,) or not np.isfinite(sr).all() or (sr < 0).any():
            raise InputError(f"{where}: setpoint_range = {setpoint_range!r}: needs 4 half-widths >= 0 (x, y, z in m; "
                             "psi in rad)")
        if not isinstance(tether, (bool, np.bool_)):
            raise InputError(f"{where}: tether = {tether!r}: needs True or False")
        self.tether = bool(tether)
        w = dict(REWARD_WEIGHTS)
        if reward_weights is not None:
            if not isinstance(reward_weights, dict):
                raise InputError(f"{where}: reward_weights = {reward_weights!r}: needs a dict with keys among "
                                 f"{', '.join(REWARD_WEIGHTS)}")
            for k, v in reward_weights.items():
                if k not in REWARD_WEIGHTS:
                    raise InputError(f"{where}: reward_weights[{k!r}]: unknown; keys are {', '.join(REWARD_WEIGHTS)}")
                w[k] = _number(f"reward_weights[{k!r}]", v, low=0.0, where=where)
        self.weights = w

        v = load_vehicle(vehicle, where)
        if self.tether:
            if v.spec.tether is None:
                raise InputError(f"{where}: tether = True but the vehicle file {v.source} has no [tether] table")
            if v.tether_fit is None:
                from rovlab.sim.tether import with_tether

                v = with_tether(v)
        try:
            check_step(v, self.dt)
        except InputError as exc:
            raise InputError(f"{where}: control_dt = {self.control_dt:g} s with substeps = {self.substeps}: {exc}") from None
        self.vehicle = v
        self.n = v.n_thrusters
        self.dofs = v.channels.index
        ctrl = set(int(i) for i in self.dofs)
        # set-point offsets (the entries of setpoint_range, by name) only in the DOFs the vehicle controls
        self.setpoint_range = sr * np.array([dof_index(n) in ctrl for n in SETPOINT_NAMES], float)

        # randomisation: the task's scenario draws, the caller's on top (None removes a key)
        spec = default_randomization(task, self.tether)
        if randomize is not None:
            if not isinstance(randomize, dict):
                raise InputError(f"{where}: randomize = {randomize!r}: needs a dict of field -> distribution "
                                 "(docs/gym.md)")
            # the caller's current speed replaces the task's current fraction (and the other way
            # round): they are two spellings of one draw, and a key given replaces the default
            keys = {str(k).removeprefix("vehicle.") for k in randomize}
            for mine, default in (("scenario.current_speed", "scenario.current_fraction"),
                                  ("scenario.current_fraction", "scenario.current_speed")):
                if mine in keys and default not in keys:
                    spec.pop(default, None)
            spec.update(randomize)
        scen_ok = ("current_speed", "current_fraction", "current_direction", "current_attack")
        if self.tether:
            scen_ok += ("boat_drift", "boat_drift_direction", "drift_time")
        try:
            self.randomization: Randomization = parse_randomization(spec, where=f"{where}: randomize",
                                                                    scenario_fields=scen_ok)
        except InputError as exc:
            if not self.tether and ("boat_drift" in str(exc) or "drift_time" in str(exc)):
                raise InputError(f"{exc} (the tether fields need tether=True)") from None
            raise
        if "current_fraction" in self.randomization.scenario and self.randomization.scenario[
                "current_fraction"].low < 0:
            raise InputError(f"{where}: randomize['scenario.current_fraction'] can draw a negative fraction; "
                             "bound it at 0")
        self.randomization.check(v)
        self.pool = None
        if vehicle_pool is not None:
            for name, val, low in (("vehicle_pool", vehicle_pool, 1), ("pool_seed", pool_seed, 0)):
                if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < low:
                    raise InputError(f"{where}: {name} = {val!r}: needs a whole number >= {low}")
            if not self.randomization.draws_vehicle:
                raise InputError(f"{where}: vehicle_pool = {vehicle_pool!r} but randomize draws no vehicle field")
            # drawn once, from pool_seed: the same pool for every environment made with this seed
            prng = np.random.default_rng(int(pool_seed))
            self.pool = [self.randomization.draw_vehicle(v, prng) for _ in range(int(vehicle_pool))]
        self._limits = (current_limit_table(v) if "current_fraction" in self.randomization.scenario else None)

        # tracking: a horizontal circle at a speed from the vehicle's surge thrust
        self.radius = _number("radius", radius, low=0.0, strict=True, where=where)
        if task == "tracking":
            missing = [n for i, n in ((0, "x"), (5, "psi")) if i not in ctrl]
            if missing:
                raise InputError(f"{where}: the tracking task needs surge and heading control; {v.name} does not "
                                 f"control {', '.join(missing)}")
            if speed is None:
                from rovlab.linear.plants import channel_data

                sf = _number("speed_fraction", speed_fraction, low=0.0, strict=True, where=where)
                top = float(channel_data(v, v.channels).top_speed[list(self.dofs).index(0)])
                self.speed = sf * top if np.isfinite(top) else sf
            else:
                self.speed = _number("speed", speed, low=0.0, strict=True, where=where)
        else:
            self.speed = 0.0

        self.scenario = Scenario(duration=self.control_dt, dt=self.dt, controller_dt=self.control_dt,
                                 tether=self.tether, name=f"gym-{task}")
        self.plant = BatchPlant([v] * self.N, self.scenario, command="tau" if action == "tau" else "thrust")
        self.nx = self.plant.n_states
        from rovlab.sim.batch import clip_allocator

        self._pinv_nominal = np.asarray(clip_allocator(v).pseudo_inverse, float)
        self.vehicles = [v] * self.N
        self._set_vehicle_arrays(np.arange(self.N), self.vehicles)

        # spaces (as arrays; the gymnasium classes wrap them)
        if action == "thrust":
            self.action_low, self.action_high = v.allocation.f_min.copy(), v.allocation.f_max.copy()
        else:
            lo, hi = v.allocator.capacity(tuple(int(i) for i in self.dofs))
            self.action_low, self.action_high = np.asarray(lo, float), np.asarray(hi, float)
        big = 2.0 * self.max_distance
        self.thrust_low, self.thrust_high = self._thrust_bounds()
        low = [-big, -big, -big, -np.pi] + list(-BOUNDS[0:6]) + [-np.pi / 2, -np.pi / 2] + list(self.thrust_low)
        if task == "tracking":
            low += list(-BOUNDS[0:3]) + [-BOUNDS[5]]
        self.obs_low = np.array(low, float)
        self.obs_high = -self.obs_low
        self.obs_high[12:12 + self.n] = self.thrust_high
        self.obs_dim = self.obs_low.size
        self.penalty_rate = (w["position"] * self.max_distance ** 2 + w["heading"] * np.pi ** 2 + w["effort"])

        N = self.N
        self.t = np.zeros(N)
        self.steps = np.zeros(N, np.int64)
        self.eta_ref = np.zeros((N, 6))          # station keeping: the set point
        self.path = np.zeros((N, 5))             # tracking: centre x, y (m), depth (m), phase at t = 0, direction
        self.current = np.zeros((N, 3))
        self.drift = np.zeros((N, 2))
        self.drift_time = np.zeros(N)
        self.demand = np.zeros((N, self.n))
        self.drawn = [dict() for _ in range(N)]
        self.rngs = [None] * N
        self.X = np.zeros((N, self.nx))

    def _thrust_bounds(self):
        """The range of the delivered thrust (N): the saturated demands times the thrusters' DC
        gain (first order), the steady thrust at the largest voltage (DC motor); unbounded when
        the randomisation draws thruster fields."""
        v = self.vehicle
        if any(k.startswith(("thrusters", "thruster_model")) for k in self.randomization.vehicle):
            return np.full(self.n, -np.inf), np.full(self.n, np.inf)
        lo, hi = v.allocation.f_min.astype(float), v.allocation.f_max.astype(float)
        if v.thruster_model == "first_order":
            k = np.asarray(v.params.tp, float)[:, 1]
            return np.minimum(k * lo, lo), np.maximum(k * hi, hi)
        if v.thruster_model == "dc_motor":
            from rovlab.model.thruster_curves import dc_motor_steady_thrust

            m = v.spec.thruster_model.dc_motor
            f = abs(dc_motor_steady_thrust(m.V_max, m)), abs(dc_motor_steady_thrust(-m.V_max, m))
            return np.full(self.n, -max(f)), np.full(self.n, max(f))
        return lo, hi

    # ------------------------------------------------------------------ vehicles
    def _set_vehicle_arrays(self, idx, vehicles):
        if not hasattr(self, "fmin"):
            self.fmin = np.zeros((self.N, self.n))
            self.fmax = np.zeros((self.N, self.n))
            self.pinv = np.zeros((self.N, self.n, 6)) if self.action == "tau" else None
            self.kt = np.zeros((self.N, 2, self.n))
        from rovlab.sim.batch import clip_allocator

        for i, v in zip(idx, vehicles):
            self.fmin[i], self.fmax[i] = v.allocation.f_min, v.allocation.f_max
            if self.pinv is not None:
                self.pinv[i] = (self._pinv_nominal if v is self.vehicle
                                else np.asarray(clip_allocator(v).pseudo_inverse, float))
            self.kt[i] = np.asarray(v.params.tp, float)[:, 6:8].T
        self.inv_pos = 1.0 / self.fmax
        self.inv_neg = 1.0 / np.where(self.fmin < 0, -self.fmin, np.inf)

    # ------------------------------------------------------------------ episodes
    def reset(self, idx, rngs) -> None:
        """Start new episodes in environments ``idx`` with the generators ``rngs`` (kept for the
        episodes after)."""
        idx = np.asarray(idx, np.int64)
        rz = self.randomization
        x0 = self.X.copy()
        new_v, new_i = [], []
        for i, rng in zip(idx, rngs):
            self.rngs[i] = rng
            # the draws, in this order: start heading, set point or path, scenario, vehicle
            psi0 = float(rng.uniform(-self.heading_range, self.heading_range)) if self.heading_range > 0 else 0.0
            off = rng.uniform(-1.0, 1.0, 4) * self.setpoint_range
            if self.task == "station_keeping":
                psi_ref = (psi0 + off[3] + np.pi) % (2 * np.pi) - np.pi
                self.eta_ref[i] = (off[0], off[1], off[2], 0.0, 0.0, psi_ref)
            else:
                direction = 1.0 if rng.uniform() < 0.5 else -1.0
                psi_ref = psi0
                # the circle through the start, tangent to the start heading, turning to starboard
                # (direction +1) or to port (-1); phase of the start on it
                cx = -direction * self.radius * math.sin(psi0)
                cy = direction * self.radius * math.cos(psi0)
                self.path[i] = (cx, cy, off[2], psi0 - direction * np.pi / 2, direction)
            values = rz.draw_scenario(rng) if rz.scenario else {}
            fields = scenario_fields(values, current_limit=(
                (lambda d, a, _p=psi_ref: _limit_at(self._limits, d - _p)) if self._limits is not None else None))
            cur = fields.get("current", (0.0, 0.0, 0.0))
            self.current[i] = current_velocity_ned(*cur)
            self.drift[i] = fields.get("boat_drift", (0.0, 0.0))
            self.drift_time[i] = fields.get("drift_time", 0.0)
            drawn = {f"scenario.{k}": v for k, v in values.items()}
            if rz.draws_vehicle:
                if self.pool is not None:
                    k = int(rng.integers(len(self.pool)))
                    veh, changes = self.pool[k]
                    drawn["vehicle_pool_index"] = k
                else:
                    veh, changes = rz.draw_vehicle(self.vehicle, rng)
                new_v.append(veh)
                new_i.append(int(i))
                drawn.update(changes)
            self.drawn[i] = drawn
            x = np.zeros(self.nx)
            x[11] = psi0
            x0[i] = x
        if new_i:
            self.plant.set_vehicles(new_i, new_v)
            for i, veh in zip(new_i, new_v):
                self.vehicles[i] = veh
            self._set_vehicle_arrays(new_i, new_v)
        mask = np.zeros(self.N, bool)
        mask[idx] = True
        self.plant.reset(x0, mask)
        self.X[idx] = x0[idx]
        self.t[idx] = 0.0
        self.steps[idx] = 0
        self.demand[idx] = 0.0
        boat = np.zeros((idx.size, 2)) if self.tether else None
        self.plant.set_disturbances(idx, current=self.current[idx], boat_drift=boat)

    # ------------------------------------------------------------------ stepping
    def commands(self, actions, ignore=None):
        """(plant commands, thrust demands (N, n) after saturation) of the actions; those of the
        environments ``ignore`` (starting anew) are not applied (zero).  A non-finite action is
        refused, naming the environment: clipped, NaN would pass as a saturated thrust."""
        try:
            A = np.asarray(actions, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{self.where}: action {actions!r}: needs numbers ({self._action_words()})") from None
        m = self.action_low.size
        if A.shape != (self.N, m):
            if A.size == self.N * m:
                A = A.reshape(self.N, m)
            else:
                raise InputError(f"{self.where}: action of shape {np.shape(actions)}; needs "
                                 f"{(m,) if self.N == 1 else (self.N, m)} ({self._action_words()})")
        if ignore is not None and len(ignore):
            A = A.copy()
            A[ignore] = 0.0
        bad = np.flatnonzero(~np.isfinite(A).all(axis=1))
        if bad.size:
            i = int(bad[0])
            env = "" if self.N == 1 else f" of environment {i}" + (f" (and {bad.size - 1} more)" if bad.size > 1 else "")
            raise InputError(f"{self.where}: the action{env} is not finite: {A[i].tolist()}; a policy must give "
                             f"finite {self._action_words()}")
        if self.action == "thrust":
            return A, np.minimum(np.maximum(A, self.fmin), self.fmax)
        tau = np.zeros((self.N, 6))
        tau[:, self.dofs] = A
        demand = np.einsum("bij,bj->bi", self.pinv, tau)
        return tau, np.minimum(np.maximum(demand, self.fmin), self.fmax)

    def _action_words(self):
        if self.action == "thrust":
            return f"{self.n} thrust demands, N"
        from rovlab.signals import TAU_NAMES

        return "generalised forces " + ", ".join(TAU_NAMES[i] for i in self.dofs)

    def advance(self, actions, reset_idx=None):
        """Step every environment with its action; returns (rewards, terminated, truncated).
        The states are in ``X``; `observe` makes the observations.

        ``reset_idx``: environments that start a new episode instead (next-step autoreset):
        their actions are integrated and thrown away, they get their first state, reward 0 and
        neither flag."""
        cmd, demand = self.commands(actions, reset_idx)
        if self.tether:
            with np.errstate(divide="ignore", invalid="ignore"):
                ramp = np.where(self.drift_time > 0, np.clip(self.t / self.drift_time, 0.0, 1.0), 1.0)
            self.plant.set_disturbances(None, boat_drift=self.drift * ramp[:, None])
        self.X = self.plant.step(cmd)
        self.demand = demand
        self.t = (self.steps + 1) * self.control_dt
        self.steps += 1
        if reset_idx is not None and len(reset_idx):
            self.reset(reset_idx, [self.rngs[i] for i in reset_idx])
            demand = self.demand
        X = self.X
        e, sq = self._errors(X)
        w = self.weights
        u = np.where(demand > 0, demand * self.inv_pos, demand * self.inv_neg)
        cost = w["position"] * sq + w["heading"] * e[3] ** 2 + (w["effort"] / self.n) * np.einsum("ij,ij->i", u, u)
        if w["velocity"]:
            nu = X[:, 0:6]
            cost = cost + w["velocity"] * np.einsum("ij,ij->i", nu, nu)
        reward = -self.control_dt * cost
        tilt = np.maximum(np.abs(X[:, 9]), np.abs(X[:, 10]))
        bad = ~np.isfinite(reward)
        terminated = (sq > self.max_distance ** 2) | (tilt > self.max_tilt) | self.plant.diverged | bad
        if terminated.any():
            # a terminated episode costs what the worst admissible state would have cost to its
            # end, so that ending an episode early never pays
            left = np.maximum(self.max_steps - self.steps[terminated], 0) * self.control_dt
            rt = reward[terminated]
            reward[terminated] = np.where(np.isfinite(rt), rt, -self.penalty_rate * self.control_dt) \
                - self.penalty_rate * left
        truncated = self.steps >= self.max_steps
        if reset_idx is not None and len(reset_idx):
            reward[reset_idx] = 0.0
            terminated[reset_idx] = False
            truncated[reset_idx] = False
        self._e = e
        return reward, terminated, truncated

    def _reference(self, t):
        """(p_ref (N, 3), psi_ref (N,), v_ref NED (N, 3) or None, r_ref (N,) or None)."""
        if self.task == "station_keeping":
            return self.eta_ref[:, 0:3], self.eta_ref[:, 5], None, None
        P = self.path
        s = P[:, 4]
        w = s * self.speed / self.radius
        th = P[:, 3] + w * t
        c, sn = np.cos(th), np.sin(th)
        p = np.empty((self.N, 3))
        p[:, 0] = P[:, 0] + self.radius * c
        p[:, 1] = P[:, 1] + self.radius * sn
        p[:, 2] = P[:, 2]
        psi = th + s * (np.pi / 2)
        v = np.zeros((self.N, 3))
        v[:, 0] = -self.speed * s * sn
        v[:, 1] = self.speed * s * c
        return p, (psi + np.pi) % (2 * np.pi) - np.pi, v, w

    def _errors(self, X):
        """Body-frame pose error [e_x, e_y, e_z, e_psi] (4 arrays) and |e_p|^2."""
        p_ref, psi_ref, v_ref, r_ref = self._reference(self.t)
        self._ref = (p_ref, psi_ref, v_ref, r_ref)
        ph, th, ps = X[:, 9], X[:, 10], X[:, 11]
        self._trig = (np.cos(ph), np.sin(ph), np.cos(th), np.sin(th), np.cos(ps), np.sin(ps))
        d = p_ref - X[:, 6:9]
        ex, ey, ez = self._to_body(d[:, 0], d[:, 1], d[:, 2])
        epsi = (psi_ref - ps + np.pi) % (2 * np.pi) - np.pi
        return (ex, ey, ez, epsi), d[:, 0] ** 2 + d[:, 1] ** 2 + d[:, 2] ** 2

    def _to_body(self, dx, dy, dz):
        """R(Theta)^T d (Fossen 2021 eq 2.18, ZYX)."""
        cph, sph, cth, sth, cps, sps = self._trig
        a1 = cps * dx + sps * dy
        a2 = -sps * dx + cps * dy
        b1 = cth * a1 - sth * dz
        b3 = sth * a1 + cth * dz
        return b1, cph * a2 + sph * b3, -sph * a2 + cph * b3

    def refresh(self):
        """Errors and reference of the current states (after a reset)."""
        self._e = self._errors(self.X)[0]

    def thrust(self, X):
        """(N, n) the thrust the thrusters deliver now (N)."""
        model = self.vehicle.thruster_model
        if model == "first_order":
            return X[:, 12:12 + self.n]
        if model == "static":
            return self.demand
        om = X[:, 12:12 + self.n]
        return np.where(om >= 0, self.kt[:, 0] * om * om, -self.kt[:, 1] * om * om)

    def observe(self):
        """(N, obs_dim) observations of the current states (after `advance` or `refresh`)."""
        X = self.X
        ex, ey, ez, epsi = self._e
        obs = np.empty((self.N, self.obs_dim))
        obs[:, 0] = ex
        obs[:, 1] = ey
        obs[:, 2] = ez
        obs[:, 3] = epsi
        obs[:, 4:10] = X[:, 0:6]
        obs[:, 10:12] = X[:, 9:11]
        obs[:, 12:12 + self.n] = self.thrust(X)
        if self.task == "tracking":
            _, _, v, r = self._ref
            u, vv, ww = self._to_body(v[:, 0], v[:, 1], v[:, 2])
            k = 12 + self.n
            obs[:, k] = u
            obs[:, k + 1] = vv
            obs[:, k + 2] = ww
            obs[:, k + 3] = r
        if not np.isfinite(obs).all():
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        np.maximum(obs, self.obs_low, out=obs)
        return np.minimum(obs, self.obs_high, out=obs)

    def reference(self):
        """(N, 12) [nu_ref; eta_ref]: the set point's pose and its velocity in the vehicle's body axes."""
        p, psi, v, r = self._ref
        R = np.zeros((self.N, 12))
        if v is not None:
            u, vv, ww = self._to_body(v[:, 0], v[:, 1], v[:, 2])
            R[:, 0], R[:, 1], R[:, 2], R[:, 5] = u, vv, ww, r
        R[:, 6:9] = p
        R[:, 11] = psi
        return R

    def info(self):
        """The step's information: time (s), state, reference [nu_ref; eta_ref], the current in NED
        (m/s) and the thrust demands after saturation (N)."""
        return {"time": self.t.copy(), "state": self.X.copy(), "reference": self.reference(),
                "current": self.current.copy(), "thrust_demand": self.demand.copy()}
