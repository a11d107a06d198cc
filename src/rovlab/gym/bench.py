"""Steps per second of the vector environments (for ``rovlab bench batch``).

`vector_steps_per_second` times ``env.step`` of a vector environment with random actions (drawn
before the clock starts, so sampling is not timed), after a first untimed step (compilation and
first-touch costs), autoresets included; and, for comparison, `rovlab.sim.batch.BatchPlant.step`
alone with the same commands: what the environment adds to the plant.
"""

from __future__ import annotations

import os
import time

import numpy as np

from rovlab.errors import InputError

__all__ = ["vector_steps_per_second"]


def vector_steps_per_second(num_envs: int = 1024, steps: int = 2000, *, env_id: str = "rovlab/StationKeeping-v0",
                            seed: int = 0, plant: bool = True, **env_kwargs) -> dict:
    """Measure a vector environment's steps per second.

    Parameters
    ----------
    num_envs : vehicles in the batch
    steps : timed vector steps (each ``num_envs`` environment steps); the default 2000 covers
        three episodes of the default 30 s at 20 Hz, so autoresets are in the figure
    env_id : ``"rovlab/StationKeeping-v0"`` or ``"rovlab/Tracking-v0"``
    seed : the reset seed and the seed of the random actions
    plant : also time `BatchPlant.step` alone on the environment's plant
    **env_kwargs : the environment's parameters (``action``, ``control_dt``, ``substeps``,
        ``randomize``, ...)

    Returns
    -------
    dict with ``env_steps_per_second`` (num_envs x steps / seconds), ``seconds``, ``num_envs``,
    ``steps``, ``env_id``, ``action``, ``control_dt``, ``dt``, ``substeps``, ``threads`` (numba),
    ``cpus``, ``autoresets`` (episodes ended in the timed steps) and, with ``plant``,
    ``plant_steps_per_second`` and ``env_overhead`` (the environment's time over the plant's).
    """
    import gymnasium
    from numba import get_num_threads

    import rovlab.gym  # noqa: F401  (registers the ids)

    for name, v in (("num_envs", num_envs), ("steps", steps)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise InputError(f"vector_steps_per_second: {name} = {v!r}: needs a whole number >= 1")
    if env_id not in rovlab.gym.ENV_IDS:
        raise InputError(f"vector_steps_per_second: env_id = {env_id!r}; choose one of {', '.join(rovlab.gym.ENV_IDS)}")
    envs = gymnasium.make_vec(env_id, num_envs=int(num_envs), vectorization_mode="vector_entry_point", **env_kwargs)
    u = envs.unwrapped
    rng = np.random.default_rng(seed)
    lo, hi = u.single_action_space.low, u.single_action_space.high
    pool = [rng.uniform(lo, hi, (u.num_envs, lo.size)) for _ in range(16)]
    envs.reset(seed=seed)
    envs.step(pool[0])
    ended = 0
    t0 = time.perf_counter()
    for k in range(int(steps)):
        _, _, term, trunc, _ = envs.step(pool[k % 16])
        ended += int(np.count_nonzero(term | trunc))
    seconds = time.perf_counter() - t0
    core = u.core
    out = {"env_id": env_id, "num_envs": int(num_envs), "steps": int(steps), "seconds": seconds,
           "env_steps_per_second": num_envs * steps / seconds, "action": core.action,
           "control_dt": core.control_dt, "dt": core.dt, "substeps": core.substeps,
           "threads": int(get_num_threads()), "cpus": os.cpu_count(), "autoresets": ended}
    if plant:
        p = core.plant
        cmds = [core.commands(a)[0] for a in pool]
        p.step(cmds[0])
        t0 = time.perf_counter()
        for k in range(int(steps)):
            p.step(cmds[k % 16])
        ps = time.perf_counter() - t0
        out["plant_steps_per_second"] = num_envs * steps / ps
        out["env_overhead"] = seconds / ps
    envs.close()
    return out
