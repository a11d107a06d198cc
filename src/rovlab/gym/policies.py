"""Baseline policies on the rovlab environments and episode returns.

`ControllerPolicy` turns one of rovlab's controllers (`rovlab.presets.design_controller`, the
same designs `rovlab simulate` runs) into a policy: it reads the true state, reference and time
from the step's ``info`` (the observation alone does not carry the set point's pose in NED), steps
the controller and maps its output to the environment's action.  `RandomPolicy` samples the
action space.  `run_episodes` runs a policy for N episodes and reports their returns.

A policy is a callable ``policy(observation, info) -> action``; on a vector environment it takes
and returns batches.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from rovlab.errors import InputError

__all__ = ["ControllerPolicy", "RandomPolicy", "EpisodeReport", "run_episodes"]


def _core_of(env, where):
    u = getattr(env, "unwrapped", env)
    core = getattr(u, "core", None)
    from rovlab.gym._core import Core

    if not isinstance(core, Core):
        raise InputError(f"{where}: env = {env!r} is not a rovlab environment (rovlab/StationKeeping-v0, "
                         "rovlab/Tracking-v0 or their vector versions)")
    return u, core


def _is_vector(env) -> bool:
    from gymnasium.vector import VectorEnv

    return isinstance(getattr(env, "unwrapped", env), VectorEnv)


class ControllerPolicy:
    """One of rovlab's controllers as a policy (module docstring).

    Parameters
    ----------
    env : a rovlab environment, single or vector (wrapped or not)
    name : a controller of `rovlab.presets.CONTROLLERS` with a compiled or Python law ("pd",
        "pid", "p-pi", "smc", "fuzzy", "pd-lqg-ltr", "pd-hinf", "mpc", ...)
    params : its design parameters (`rovlab.presets.parameter_names`); on the tracking task
        ``reference_model`` defaults to False (a reference model in front of a moving set point
        makes the controller lag behind it)

    The controller is designed once, on the environment's nominal vehicle (without its tether),
    at the environment's control period; under domain randomisation it meets the drawn vehicles
    as a robust baseline would.  A controller commanding generalised forces is allocated by the
    vehicle's pseudo-inverse (what the plant does with ``action="tau"``).  Each environment of a
    vector environment has its own copy, reset when its episode starts (``info["time"] == 0``).
    """

    def __init__(self, env, name: str = "pd", *, params: dict | None = None):
        from rovlab.presets import PRESETS, design_controller
        from rovlab.sim.batch import clip_allocator

        where = "ControllerPolicy"
        self.env, core = _core_of(env, where)
        self.core = core
        self.vector = _is_vector(env)
        params = dict(params or {})
        if name in PRESETS and core.task == "tracking" and "reference_model" not in params and any(
                p.name == "reference_model" for p in PRESETS[name].params):
            params["reference_model"] = False
        v = core.vehicle.with_tether_fit(None) if core.vehicle.tether_fit is not None else core.vehicle
        self.design = design_controller(v, name, params=params, dt=core.control_dt)
        self.name = name
        proto = self.design.controller
        self.output_kind = proto.output_kind
        if self.output_kind not in ("tau_c", "thrust"):
            raise InputError(f"{where}: controller {name!r} outputs {self.output_kind!r}; a policy needs 'tau_c' or "
                             "'thrust'")
        self.controllers = [copy.deepcopy(proto) for _ in range(core.N)]
        for c in self.controllers:
            c.reset()
        self._pinv = np.asarray(clip_allocator(v).pseudo_inverse, float)
        self._T = np.asarray(v.allocation.T, float)
        self._low, self._high = core.action_low, core.action_high

    def _to_action(self, u: np.ndarray) -> np.ndarray:
        core = self.core
        if core.action == "thrust":
            f = self._pinv @ u if self.output_kind == "tau_c" else u
            a = f
        else:
            tau = u if self.output_kind == "tau_c" else self._T @ u
            a = tau[core.dofs]
        return np.clip(a, self._low, self._high)

    def __call__(self, observation, info) -> np.ndarray:
        for k in ("time", "state", "reference"):
            if k not in info:
                raise InputError(f"ControllerPolicy: info has no {k!r}; pass the info of the rovlab environment's "
                                 "reset / step")
        t = np.atleast_1d(np.asarray(info["time"], float))
        X = np.atleast_2d(np.asarray(info["state"], float))
        R = np.atleast_2d(np.asarray(info["reference"], float))
        out = np.empty((t.size, self._low.size))
        for i in range(t.size):
            c = self.controllers[i]
            if t[i] == 0.0:
                c.reset()
            out[i] = self._to_action(np.asarray(c.step(float(t[i]), X[i, :12], R[i]), float))
        return out if self.vector else out[0]


class RandomPolicy:
    """Uniform random actions from the environment's action space, seeded."""

    def __init__(self, env, seed: int | None = None):
        self.space = copy.deepcopy(env.action_space)
        self.space.seed(seed)
        self.name = "random"

    def __call__(self, observation, info):
        return self.space.sample()


@dataclass(frozen=True)
class EpisodeReport:
    """Returns of a policy's episodes.

    Attributes
    ----------
    policy : str
    returns : (n,) the sum of the rewards of each episode
    lengths : (n,) steps per episode
    terminated : (n,) whether the episode ended by termination (not by its time limit)
    seeds : (n,) the reset seed of each episode (-1: continued from the environment's generator)
    """

    policy: str
    returns: np.ndarray
    lengths: np.ndarray
    terminated: np.ndarray
    seeds: np.ndarray

    @property
    def mean(self) -> float:
        return float(np.mean(self.returns))

    @property
    def std(self) -> float:
        return float(np.std(self.returns))

    def to_dict(self) -> dict:
        return {"policy": self.policy, "episodes": int(self.returns.size), "mean_return": self.mean,
                "std_return": self.std, "returns": [float(r) for r in self.returns],
                "lengths": [int(n) for n in self.lengths], "terminated": [bool(x) for x in self.terminated],
                "seeds": [int(s) for s in self.seeds]}


def run_episodes(env, policy, n_episodes: int = 10, *, seed: int = 0) -> EpisodeReport:
    """Run ``policy`` for ``n_episodes`` episodes and report their returns.

    On a single environment episode k starts with ``reset(seed=seed + k)``, so two policies run
    with the same seed meet the same set points, currents and vehicles.  On a vector environment
    (NextStep or SameStep autoreset) ``reset(seed=seed)`` seeds environment i with ``seed + i``
    and episode k is the (k // num_envs)-th episode of environment k % num_envs: for n_episodes
    <= num_envs the returns are those of the single environment's episodes.
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)) or n_episodes < 1:
        raise InputError(f"run_episodes: n_episodes = {n_episodes!r}: needs a whole number >= 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"run_episodes: seed = {seed!r}: needs a whole number >= 0")
    if not callable(policy):
        raise InputError(f"run_episodes: policy = {policy!r} is not callable (policy(observation, info) -> action)")
    name = getattr(policy, "name", type(policy).__name__)
    if not _is_vector(env):
        rets, lens, terms = [], [], []
        for k in range(int(n_episodes)):
            obs, info = env.reset(seed=int(seed) + k)
            total, n, done, term = 0.0, 0, False, False
            while not done:
                obs, r, term, trunc, info = env.step(policy(obs, info))
                total += float(r)
                n += 1
                done = term or trunc
            rets.append(total)
            lens.append(n)
            terms.append(bool(term))
        return EpisodeReport(name, np.array(rets), np.array(lens), np.array(terms),
                             int(seed) + np.arange(int(n_episodes)))
    from gymnasium.vector import AutoresetMode

    u = env.unwrapped
    if u.metadata.get("autoreset_mode") == AutoresetMode.DISABLED:
        raise InputError("run_episodes: the vector environment's autoreset is disabled; use NextStep or SameStep")
    N = u.num_envs
    per_env = -(-int(n_episodes) // N)
    obs, info = env.reset(seed=int(seed))
    ret = np.zeros(N)
    length = np.zeros(N, np.int64)
    done_eps = [[] for _ in range(N)]
    skip = np.zeros(N, bool)   # NextStep: the step after an end is the reset step
    next_step = u.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP) == AutoresetMode.NEXT_STEP
    needed = np.array([len(range(i, int(n_episodes), N)) for i in range(N)])
    while any(len(done_eps[i]) < needed[i] for i in range(N)):
        obs, r, term, trunc, info = env.step(policy(obs, info))
        live = ~skip
        ret[live] += r[live]
        length[live] += 1
        ended = (term | trunc) & live
        for i in np.flatnonzero(ended):
            if len(done_eps[i]) < per_env:
                done_eps[i].append((ret[i], length[i], bool(term[i])))
            ret[i], length[i] = 0.0, 0
        skip = ended if next_step else np.zeros(N, bool)
    rets, lens, terms, seeds = [], [], [], []
    for k in range(int(n_episodes)):
        i, j = k % N, k // N
        r_, n_, t_ = done_eps[i][j]
        rets.append(r_)
        lens.append(n_)
        terms.append(t_)
        seeds.append(int(seed) + i if j == 0 else -1)
    return EpisodeReport(name, np.array(rets), np.array(lens), np.array(terms), np.array(seeds))
