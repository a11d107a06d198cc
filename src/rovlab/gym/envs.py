"""The Gymnasium environments: station keeping and trajectory tracking, single and vectorised.

Spaces, reward, termination and randomisation: docs/gym.md.  Every environment runs the same
core (`rovlab.gym._core.Core`) on one `rovlab.sim.batch.BatchPlant`: a single environment is
one vehicle, a vector environment ``num_envs`` vehicles stepped together in one compiled,
parallel call per step.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from rovlab.errors import InputError
from rovlab.gym._core import (CONTROL_DT, EPISODE_SECONDS, MAX_DISTANCE, MAX_TILT, SETPOINT_RANGE,
                              TRACKING_RADIUS, TRACKING_SPEED_FRACTION, Core)

__all__ = ["StationKeepingEnv", "TrackingEnv", "StationKeepingVectorEnv", "TrackingVectorEnv"]


def _spaces(core: Core):
    act = spaces.Box(core.action_low.copy(), core.action_high.copy(), dtype=np.float64)
    obs = spaces.Box(core.obs_low.copy(), core.obs_high.copy(), dtype=np.float64)
    return act, obs


def _check_options(options, where, allowed=()):
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise InputError(f"{where}.reset: options = {options!r}: needs a dict or None")
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise InputError(f"{where}.reset: unknown option(s) {unknown}"
                         + (f"; options are {', '.join(allowed)}" if allowed else "; this environment takes none"))
    return options


#: the parameters only the tracking task takes
_TRACKING_ONLY = ("radius", "speed", "speed_fraction")


def _check_task(task: str, given: dict, where: str) -> None:
    """Refuse a keyword the environment does not take, instead of ignoring it (a station-keeping
    environment given a tracking radius) or failing deep inside with a TypeError."""
    if not given:
        return
    tracking = sorted(k for k in given if k in _TRACKING_ONLY)
    if tracking and task != "tracking":
        raise InputError(f"{where}: {', '.join(tracking)}: {'a parameter' if len(tracking) == 1 else 'parameters'} "
                         "of the tracking task (rovlab/Tracking-v0); "
                         f"this {task.replace('_', ' ')} environment does not move its set point")
    unknown = sorted(k for k in given if k not in _TRACKING_ONLY)
    if unknown:
        raise InputError(f"{where}: unknown parameter(s) {', '.join(unknown)}; see docs/gym.md for the environments' "
                         "parameters")


def _no_render(render_mode, where):
    if render_mode is not None:
        raise InputError(f"{where}: render_mode = {render_mode!r}; the rovlab environments do not render "
                         "(plot an episode's states with rovlab.plot instead)")


class _SingleEnv(gymnasium.Env):
    """One vehicle (module docstring); subclasses set the task."""

    _task = ""
    metadata = {"render_modes": []}

    def __init__(self, vehicle=None, *, action: str = "thrust", control_dt: float = CONTROL_DT, substeps: int = 1,
                 episode_seconds: float = EPISODE_SECONDS, setpoint_range=SETPOINT_RANGE,
                 start_heading_range: float = math.pi, max_distance: float = MAX_DISTANCE,
                 max_tilt: float = MAX_TILT, tether: bool = False, randomize: dict | None = None,
                 reward_weights: dict | None = None, vehicle_pool: int | None = None, pool_seed: int = 0,
                 render_mode=None, **task):
        where = type(self).__name__
        _no_render(render_mode, where)
        _check_task(self._task, task, where)
        self._core = Core(1, self._task, vehicle=vehicle, action=action, control_dt=control_dt, substeps=substeps,
                          episode_seconds=episode_seconds, setpoint_range=setpoint_range,
                          start_heading_range=start_heading_range, max_distance=max_distance, max_tilt=max_tilt,
                          tether=tether, randomize=randomize, reward_weights=reward_weights, vehicle_pool=vehicle_pool,
                          pool_seed=pool_seed, where=where, **task)
        self.action_space, self.observation_space = _spaces(self._core)
        self.metadata = {"render_modes": [], "render_fps": 1.0 / self._core.control_dt}
        self.render_mode = None
        self._done = None

    # the set-up, for policies and users
    @property
    def vehicle(self):
        """The vehicle as given (the one domain randomisation draws around)."""
        return self._core.vehicle

    @property
    def episode_vehicle(self):
        """The vehicle of the running episode (drawn when vehicle fields are randomised)."""
        return self._core.vehicles[0]

    @property
    def core(self) -> Core:
        return self._core

    @property
    def control_dt(self) -> float:
        return self._core.control_dt

    @property
    def task(self) -> str:
        return self._task

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode (docs/gym.md: what is drawn); ``info`` as in `step` plus
        ``"randomized"``, the values drawn for this episode by field."""
        super().reset(seed=seed)
        _check_options(options, type(self).__name__)
        c = self._core
        c.reset([0], [self.np_random])
        c.refresh()
        self._done = False
        info = {k: v[0] for k, v in c.info().items()}
        info["randomized"] = dict(c.drawn[0])
        return c.observe()[0], info

    def step(self, action):
        if self._done is None:
            raise InputError(f"{type(self).__name__}.step: call reset() first")
        if self._done:
            raise InputError(f"{type(self).__name__}.step: the episode has ended (terminated or truncated); "
                             "call reset()")
        c = self._core
        a = np.asarray(action, dtype=float)
        if a.shape != self.action_space.shape:
            raise InputError(f"{type(self).__name__}.step: action of shape {a.shape}; needs "
                             f"{self.action_space.shape} ({c._action_words()})")
        r, term, trunc = c.advance(a[None, :])
        obs = c.observe()[0]
        self._done = bool(term[0] or trunc[0])
        return obs, float(r[0]), bool(term[0]), bool(trunc[0]), {k: v[0] for k, v in c.info().items()}

    def render(self):
        return None


class StationKeepingEnv(_SingleEnv):
    """``rovlab/StationKeeping-v0``: hold a set point drawn near the start under current (and
    the tether's pull); docs/gym.md."""

    _task = "station_keeping"


class TrackingEnv(_SingleEnv):
    """``rovlab/Tracking-v0``: follow a set point moving on a horizontal circle; docs/gym.md.

    Extra parameters: ``radius`` (m, default 2), ``speed`` (m/s; default ``speed_fraction`` (0.5)
    of the vehicle's top surge speed, `rovlab.linear.plants.channel_data`)."""

    _task = "tracking"

    def __init__(self, vehicle=None, *, radius: float = TRACKING_RADIUS, speed: float | None = None,
                 speed_fraction: float = TRACKING_SPEED_FRACTION, **kw):
        super().__init__(vehicle, radius=radius, speed=speed, speed_fraction=speed_fraction, **kw)


class _VectorEnv(VectorEnv):
    """``num_envs`` vehicles stepped together (module docstring); subclasses set the task.

    Autoreset (gymnasium >= 1.0, ``metadata["autoreset_mode"]``): ``"NextStep"`` (default: the
    step after an episode ends resets that environment, ignores its action and returns its first
    observation with reward 0), ``"SameStep"`` (reset in the step that ends it; the last
    observation and info are in ``info["final_obs"]`` and ``info["final_info"]``, masked by
    ``info["_final_obs"]``), or ``"Disabled"`` (reset them with ``reset(options={"reset_mask":
    mask})``).

    Seeding as `gymnasium.vector.SyncVectorEnv`: ``reset(seed=s)`` seeds environment i with
    ``s + i`` (a list gives one seed each), so environment i runs what a single environment reset
    with seed ``s + i`` runs; later episodes continue each environment's generator.
    """

    _task = ""

    def __init__(self, num_envs: int = 1, vehicle=None, *, autoreset_mode="NextStep", max_episode_steps=None,
                 action: str = "thrust", control_dt: float = CONTROL_DT, substeps: int = 1,
                 episode_seconds: float = EPISODE_SECONDS, setpoint_range=SETPOINT_RANGE,
                 start_heading_range: float = math.pi, max_distance: float = MAX_DISTANCE,
                 max_tilt: float = MAX_TILT, tether: bool = False, randomize: dict | None = None,
                 reward_weights: dict | None = None, vehicle_pool: int | None = None, pool_seed: int = 0,
                 render_mode=None, **task):
        where = type(self).__name__
        _no_render(render_mode, where)
        _check_task(self._task, task, where)
        try:
            mode = autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else AutoresetMode(autoreset_mode)
        except ValueError:
            raise InputError(f"{where}: autoreset_mode = {autoreset_mode!r}; choose one of "
                             f"{', '.join(m.value for m in AutoresetMode)}") from None
        if max_episode_steps is not None:
            # gymnasium.make_vec passes the registry's episode length this way
            if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer)) \
                    or max_episode_steps < 1:
                raise InputError(f"{where}: max_episode_steps = {max_episode_steps!r}: needs a whole number >= 1")
            episode_seconds = int(max_episode_steps) * float(control_dt)
        self._core = Core(num_envs, self._task, vehicle=vehicle, action=action, control_dt=control_dt,
                          substeps=substeps, episode_seconds=episode_seconds, setpoint_range=setpoint_range,
                          start_heading_range=start_heading_range, max_distance=max_distance, max_tilt=max_tilt,
                          tether=tether, randomize=randomize, reward_weights=reward_weights, vehicle_pool=vehicle_pool,
                          pool_seed=pool_seed, where=where, **task)
        self.num_envs = self._core.N
        self.single_action_space, self.single_observation_space = _spaces(self._core)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.metadata = {"render_modes": [], "render_fps": 1.0 / self._core.control_dt, "autoreset_mode": mode}
        self.autoreset_mode = mode
        self.render_mode = None
        self._pending = np.zeros(self.num_envs, bool)
        self._started = False

    @property
    def vehicle(self):
        return self._core.vehicle

    @property
    def episode_vehicles(self) -> list:
        """The vehicles of the running episodes (drawn when vehicle fields are randomised)."""
        return list(self._core.vehicles)

    @property
    def core(self) -> Core:
        return self._core

    @property
    def control_dt(self) -> float:
        return self._core.control_dt

    @property
    def task(self) -> str:
        return self._task

    def reset(self, *, seed=None, options: dict | None = None):
        """Reset every environment, or those of ``options["reset_mask"]`` (a (num_envs,) bool array)."""
        where = type(self).__name__
        options = _check_options(options, where, ("reset_mask",))
        N = self.num_envs
        if seed is None:
            seeds = [None] * N
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            if seed < 0:
                raise InputError(f"{where}.reset: seed = {seed!r}: needs a whole number >= 0")
            super().reset(seed=int(seed))
            seeds = [int(seed) + i for i in range(N)]
        elif isinstance(seed, (list, tuple)) and len(seed) == N:
            seeds = list(seed)
        else:
            raise InputError(f"{where}.reset: seed = {seed!r}: needs None, a whole number or a list of {N} seeds")
        mask = options.get("reset_mask")
        if mask is None:
            idx = np.arange(N)
        else:
            mask = np.asarray(mask)
            if mask.shape != (N,) or mask.dtype != np.bool_ or not mask.any():
                raise InputError(f"{where}.reset: options['reset_mask'] needs a ({N},) bool array with a True entry")
            idx = np.flatnonzero(mask)
        c = self._core
        rngs = []
        for i in idx:
            s = seeds[i]
            if s is not None:
                rngs.append(seeding.np_random(int(s))[0])
            else:
                rngs.append(c.rngs[i] if c.rngs[i] is not None else seeding.np_random()[0])
        c.reset(idx, rngs)
        c.refresh()
        self._pending[idx] = False
        self._started = True
        return c.observe(), c.info()

    def step(self, actions):
        where = type(self).__name__
        if not self._started:
            raise InputError(f"{where}.step: call reset() first")
        c = self._core
        pending = self._pending
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and pending.any():
            raise InputError(f"{where}.step: environments {np.flatnonzero(pending).tolist()} have ended and "
                             "autoreset is disabled: reset them with reset(options={'reset_mask': mask})")
        next_step = mode == AutoresetMode.NEXT_STEP
        reward, term, trunc = c.advance(actions, np.flatnonzero(pending) if next_step and pending.any() else None)
        info = None
        if next_step:
            obs = c.observe()
        elif mode == AutoresetMode.SAME_STEP:
            done = term | trunc
            obs = c.observe()
            if done.any():
                idx = np.flatnonzero(done)
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in idx:
                    final_obs[i] = obs[i].copy()
                final = c.info()
                final_info = dict(final)
                final_info.update({f"_{k}": done.copy() for k in final})
                c.reset(idx, [c.rngs[i] for i in idx])
                c.refresh()
                obs = c.observe()
                info = c.info()
                info.update({"final_obs": final_obs, "_final_obs": done.copy(), "final_info": final_info,
                             "_final_info": done.copy()})
        else:
            obs = c.observe()
        self._pending = term | trunc
        return obs, reward, term, trunc, (c.info() if info is None else info)

    def render(self):
        return None

    def close_extras(self, **kwargs):
        self._started = False


class StationKeepingVectorEnv(_VectorEnv):
    """``num_envs`` x ``rovlab/StationKeeping-v0`` in one batched plant (`_VectorEnv`)."""

    _task = "station_keeping"


class TrackingVectorEnv(_VectorEnv):
    """``num_envs`` x ``rovlab/Tracking-v0`` in one batched plant (`_VectorEnv`)."""

    _task = "tracking"

    def __init__(self, num_envs: int = 1, vehicle=None, *, radius: float = TRACKING_RADIUS,
                 speed: float | None = None, speed_fraction: float = TRACKING_SPEED_FRACTION, **kw):
        super().__init__(num_envs, vehicle, radius=radius, speed=speed, speed_fraction=speed_fraction, **kw)
