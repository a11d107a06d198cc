"""Gymnasium environments on rovlab's batched vehicle model (docs/gym.md).

Importing this package registers

* ``rovlab/StationKeeping-v0`` (`StationKeepingEnv`; vector: `StationKeepingVectorEnv`)
* ``rovlab/Tracking-v0`` (`TrackingEnv`; vector: `TrackingVectorEnv`)

with Gymnasium (gymnasium >= 1.0 loads no plugin entry points, so the import is the
registration; ``gymnasium.make("rovlab.gym:rovlab/StationKeeping-v0")`` imports it for you)::

    import gymnasium
    import rovlab.gym

    env = gymnasium.make("rovlab/StationKeeping-v0", vehicle=None)          # the RRC ROV II
    envs = gymnasium.make_vec("rovlab/StationKeeping-v0", num_envs=1024,
                              vectorization_mode="vector_entry_point")      # one batched plant

Baselines: `ControllerPolicy` (rovlab's controllers as policies), `RandomPolicy`, and
`run_episodes` (returns per episode).  Speed: `rovlab.gym.bench.vector_steps_per_second`.
Domain randomisation takes the distributions of `rovlab.sim.distributions`.

Gymnasium is an optional dependency: ``pip install "rovlab[gym]"``.  Nothing outside this
package imports it.
"""

from __future__ import annotations

try:
    import gymnasium as _gymnasium
except ImportError as _exc:  # pragma: no cover - exercised in a subprocess by the tests
    raise ImportError('rovlab.gym needs gymnasium >= 1.0, an optional dependency of rovlab: '
                      'pip install "rovlab[gym]"') from _exc

if int(_gymnasium.__version__.split(".")[0]) < 1:  # pragma: no cover
    raise ImportError(f"rovlab.gym needs gymnasium >= 1.0 (found {_gymnasium.__version__}): "
                      'pip install "rovlab[gym]"')

from rovlab.gym.envs import StationKeepingEnv, StationKeepingVectorEnv, TrackingEnv, TrackingVectorEnv  # noqa: E402
from rovlab.gym.policies import ControllerPolicy, EpisodeReport, RandomPolicy, run_episodes  # noqa: E402

__all__ = ["StationKeepingEnv", "TrackingEnv", "StationKeepingVectorEnv", "TrackingVectorEnv", "ControllerPolicy",
           "RandomPolicy", "EpisodeReport", "run_episodes", "ENV_IDS"]

#: the registered environment ids
ENV_IDS = ("rovlab/StationKeeping-v0", "rovlab/Tracking-v0")


def _register() -> None:
    reg = _gymnasium.envs.registration.registry
    for env_id, name in zip(ENV_IDS, ("StationKeeping", "Tracking")):
        if env_id in reg:
            continue
        _gymnasium.register(id=env_id, entry_point=f"rovlab.gym.envs:{name}Env",
                            vector_entry_point=f"rovlab.gym.envs:{name}VectorEnv")


_register()
