"""The Gymnasium environments of rovlab.gym: conformance, vector = single, autoreset, baselines,
randomisation and argument errors."""

import math
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import rovlab.gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from rovlab.errors import InputError  # noqa: E402
from rovlab.gym import (ControllerPolicy, RandomPolicy, StationKeepingEnv, StationKeepingVectorEnv,  # noqa: E402
                        TrackingEnv, TrackingVectorEnv, run_episodes)

SINGLE = {"rovlab/StationKeeping-v0": StationKeepingEnv, "rovlab/Tracking-v0": TrackingEnv}
VECTOR = {"rovlab/StationKeeping-v0": StationKeepingVectorEnv, "rovlab/Tracking-v0": TrackingVectorEnv}


def _quiet_check(env):
    with warnings.catch_warnings():
        # the checker recommends actions normalised to [-1, 1]; ours are SI (N, N m) by design
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env.unwrapped)


@pytest.mark.parametrize("env_id", rovlab.gym.ENV_IDS)
@pytest.mark.parametrize("kw", [{}, {"action": "tau"}, {"tether": True},
                                {"randomize": {"rigid_body.mass": ("uniform", 0.8, 1.2)}}],
                         ids=["thrust", "tau", "tether", "randomized"])
def test_the_environment_checker_passes(env_id, kw):
    env = gymnasium.make(env_id, **kw)
    assert isinstance(env.unwrapped, SINGLE[env_id])
    _quiet_check(env)


def test_every_registered_rovlab_id_is_checked():
    ours = sorted(k for k in gymnasium.registry if k.startswith("rovlab/"))
    assert ours == sorted(rovlab.gym.ENV_IDS)


def test_module_prefixed_id_imports_rovlab_gym():
    env = gymnasium.make("rovlab.gym:rovlab/StationKeeping-v0")
    assert isinstance(env.unwrapped, StationKeepingEnv)


@pytest.mark.parametrize("env_id", rovlab.gym.ENV_IDS)
def test_make_vec_builds_one_batched_plant(env_id):
    envs = gymnasium.make_vec(env_id, num_envs=8, vectorization_mode="vector_entry_point", action="tau")
    u = envs.unwrapped
    assert isinstance(u, VECTOR[env_id]) and u.num_envs == 8 and u.core.plant.B == 8
    assert envs.observation_space.shape == (8,) + u.single_observation_space.shape
    assert envs.action_space.shape == (8, u.vehicle.channels.n)
    assert u.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    obs, info = envs.reset(seed=0)
    assert obs.shape == envs.observation_space.shape and info["state"].shape == (8, u.vehicle.n_states)
    # make_vec's max_episode_steps is the episode length
    envs = gymnasium.make_vec(env_id, num_envs=2, max_episode_steps=7)
    assert envs.unwrapped.core.max_steps == 7


def _replay_single(cls, kw, seed, actions):
    """A single environment run with NextStep autoreset by hand: (obs, rewards, term, trunc) per step."""
    env = cls(**kw)
    o, _ = env.reset(seed=seed)
    O, R, TE, TR = [o], [0.0], [False], [False]
    ended = False
    for a in actions:
        if ended:
            o, _ = env.reset()
            r, te, tr = 0.0, False, False
        else:
            o, r, te, tr, _ = env.step(a)
        ended = te or tr
        O.append(o)
        R.append(r)
        TE.append(te)
        TR.append(tr)
    return np.array(O), np.array(R), np.array(TE), np.array(TR)


@pytest.mark.parametrize("env_id, kw", [
    ("rovlab/StationKeeping-v0", {"episode_seconds": 1.0}),
    ("rovlab/Tracking-v0", {"episode_seconds": 1.0, "tether": True, "action": "tau"}),
    ("rovlab/StationKeeping-v0", {"episode_seconds": 1.0, "max_distance": 0.6,
                                  "randomize": {"rigid_body.mass": ("uniform", 0.8, 1.2),
                                                "damping.linear": ("normal", 1.0, 0.1, {"bounds": (0.7, 1.3)})}}),
    ("rovlab/StationKeeping-v0", {"episode_seconds": 1.0, "vehicle_pool": 3,
                                  "randomize": {"added_mass.diagonal": ("log-uniform", 0.8, 1.25)}}),
], ids=["station", "tracking-tether-tau", "randomized", "pool"])
def test_vector_environment_i_is_the_single_environment_seeded_s_plus_i(env_id, kw):
    N, T, seed = 4, 50, 10
    envs = VECTOR[env_id](N, **kw)
    rng = np.random.default_rng(1)
    acts = rng.uniform(envs.single_action_space.low, envs.single_action_space.high,
                       (T, N, envs.single_action_space.shape[0]))
    obs, _ = envs.reset(seed=seed)
    O, R, TE, TR = [obs], [np.zeros(N)], [np.zeros(N, bool)], [np.zeros(N, bool)]
    for a in acts:
        o, r, te, tr, _ = envs.step(a)
        O.append(o)
        R.append(r)
        TE.append(te)
        TR.append(tr)
    O, R, TE, TR = map(np.array, (O, R, TE, TR))
    assert TR.any()    # the comparison covers an autoreset
    for i in range(N):
        so, sr, ste, st = _replay_single(SINGLE[env_id], kw, seed + i, acts[:, i])
        np.testing.assert_allclose(so, O[:, i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(sr, R[:, i], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(ste, TE[:, i])
        np.testing.assert_array_equal(st, TR[:, i])


@pytest.mark.parametrize("env_id", rovlab.gym.ENV_IDS)
def test_pd_baseline_returns_more_than_a_random_policy(env_id):
    env = gymnasium.make(env_id)
    pd = run_episodes(env, ControllerPolicy(env, "pd"), 3, seed=0)
    rnd = run_episodes(env, RandomPolicy(env, seed=0), 3, seed=0)
    assert pd.mean > rnd.mean
    assert (pd.returns > rnd.returns).all() and not pd.terminated.any()
    assert pd.to_dict()["seeds"] == [0, 1, 2]
    # the same episodes on a vector environment: the same returns
    envs = gymnasium.make_vec(env_id, num_envs=3)
    vec = run_episodes(envs, ControllerPolicy(envs, "pd"), 3, seed=0)
    np.testing.assert_allclose(vec.returns, pd.returns, rtol=1e-12, atol=1e-12)


def test_controller_policy_maps_to_either_action(rov):
    env = StationKeepingEnv(action="tau")
    pol = ControllerPolicy(env, "pid")
    obs, info = env.reset(seed=4)
    a = pol(obs, info)
    assert a.shape == (rov.channels.n,) and env.action_space.contains(a)
    env = StationKeepingEnv()
    pol = ControllerPolicy(env, "pd", params={"reference_model": False, "Ki": 0.0})
    obs, info = env.reset(seed=4)
    assert env.action_space.contains(pol(obs, info))
    with pytest.raises(InputError, match="not a rovlab environment"):
        ControllerPolicy(gymnasium.make("CartPole-v1"))
    with pytest.raises(InputError, match="unknown parameter"):
        ControllerPolicy(env, "pd", params={"gain": 1.0})


def test_next_step_autoreset_returns_the_first_observation_and_ignores_the_action():
    envs = StationKeepingVectorEnv(2, episode_seconds=0.5)       # 10 steps
    obs, info = envs.reset(seed=3)
    for k in range(10):
        obs, r, te, tr, info = envs.step(np.zeros((2, 4)))
    assert tr.all() and not te.any()
    obs_reset, r, te, tr, info = envs.step(np.full((2, 4), 70.0))
    assert (r == 0).all() and not te.any() and not tr.any() and (info["time"] == 0).all()
    assert np.all(obs_reset[:, 4:] == 0.0)       # at rest, thrust zero: the action was not applied
    # and it is the observation a fresh episode starts with: the second reset of a single env
    env = StationKeepingEnv(episode_seconds=0.5)
    env.reset(seed=3)
    first, _ = env.reset()
    np.testing.assert_array_equal(first, obs_reset[0])


def test_same_step_autoreset_reports_the_final_observation():
    envs = StationKeepingVectorEnv(2, episode_seconds=0.5, autoreset_mode="SameStep")
    ref = StationKeepingVectorEnv(2, episode_seconds=0.5)
    envs.reset(seed=3)
    ref.reset(seed=3)
    for k in range(10):
        obs, r, te, tr, info = envs.step(np.zeros((2, 4)))
        o2, r2, *_ = ref.step(np.zeros((2, 4)))
    assert tr.all() and info["_final_obs"].all()
    np.testing.assert_array_equal(np.stack(info["final_obs"]), o2)
    np.testing.assert_array_equal(r, r2)
    assert (info["time"] == 0).all() and (info["final_info"]["time"] == 0.5).all()
    o3, *_ = ref.step(np.zeros((2, 4)))
    np.testing.assert_array_equal(obs, o3)


def test_disabled_autoreset_and_partial_reset():
    envs = StationKeepingVectorEnv(3, episode_seconds=0.5, autoreset_mode="Disabled")
    obs, _ = envs.reset(seed=0)
    for k in range(10):
        obs, r, te, tr, info = envs.step(np.zeros((3, 4)))
    with pytest.raises(InputError, match="autoreset is disabled"):
        envs.step(np.zeros((3, 4)))
    mask = np.array([True, False, True])
    obs2, info2 = envs.reset(options={"reset_mask": mask})
    assert (info2["time"] == [0.0, 0.5, 0.0]).all()
    np.testing.assert_array_equal(obs2[1], obs[1])
    with pytest.raises(InputError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.zeros(3, bool)})


def test_leaving_the_radius_terminates_with_the_rest_of_the_episode_as_penalty():
    env = StationKeepingEnv(max_distance=0.5, setpoint_range=(0, 0, 0, 0), start_heading_range=0.0,
                            randomize={"scenario.current_fraction": 0.0})
    obs, info = env.reset(seed=0)
    assert np.all(obs == 0.0)
    c = env.core
    for k in range(c.max_steps):
        obs, r, te, tr, info = env.step(env.action_space.high * np.array([1, 1, 0, 0]))    # full ahead
        if te:
            break
    assert te and not tr
    assert np.hypot(*info["state"][6:8]) > 0.5
    assert r <= -c.penalty_rate * (c.max_steps - k - 1) * c.control_dt
    with pytest.raises(InputError, match="call reset"):
        env.step(np.zeros(4))


def test_a_diverging_vehicle_terminates_with_finite_observations():
    env = StationKeepingEnv()
    env.reset(seed=0)
    c = env.core
    x = c.X.copy()
    x[0, 0] = 1e4  # 10 km/s of surge: beyond every physical bound of rovlab.sim.simulate.BOUNDS
    c.plant.reset(x, np.ones(1, bool))
    obs, r, te, tr, info = env.step(np.zeros(4))
    assert te and c.plant.diverged[0]
    assert np.isfinite(obs).all() and np.isfinite(r) and env.observation_space.contains(obs)


def test_a_non_finite_action_is_refused_naming_the_environment():
    env = StationKeepingEnv()
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"the action is not finite: \[nan, 0.0, 0.0, 0.0\]"):
        env.step(np.array([np.nan, 0.0, 0.0, 0.0]))
    envs = StationKeepingVectorEnv(3, episode_seconds=0.1)  # 2 steps
    envs.reset(seed=0)
    a = np.zeros((3, 4))
    a[1, 2] = np.inf
    with pytest.raises(InputError, match="action of environment 1 is not finite"):
        envs.step(a)
    envs.step(np.zeros((3, 4)))
    envs.step(np.zeros((3, 4)))  # every episode ends: the next step resets them and ignores the actions
    obs, r, te, tr, info = envs.step(np.full((3, 4), np.nan))
    assert (r == 0).all() and (info["time"] == 0).all() and np.isfinite(obs).all()


def test_tracking_parameters_are_refused_by_station_keeping():
    with pytest.raises(InputError, match="radius: a parameter of the tracking task"):
        StationKeepingEnv(radius=3.0)
    with pytest.raises(InputError, match="speed, speed_fraction: parameters of the tracking task"):
        StationKeepingVectorEnv(2, speed=0.2, speed_fraction=0.3)
    with pytest.raises(InputError, match="unknown parameter.*radiu"):
        TrackingEnv(radiu=3.0)


def test_observation_layout_and_reference():
    env = TrackingEnv(randomize={"scenario.current_fraction": 0.0})
    obs, info = env.reset(seed=2)
    c = env.core
    x, ref = info["state"], info["reference"]
    n = env.vehicle.n_thrusters
    assert obs.shape == (16 + n,) == env.observation_space.shape
    psi = x[11]
    d = ref[6:9] - x[6:9]
    R = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
    np.testing.assert_allclose(obs[0:3], R.T @ d, atol=1e-12)
    assert obs[3] == pytest.approx((ref[11] - psi + math.pi) % (2 * math.pi) - math.pi)
    # the reference moves forward at the task's speed, turning at speed / radius
    np.testing.assert_allclose(obs[12 + n:16 + n], [c.speed, 0.0, 0.0, ref[5]], atol=1e-12)
    assert abs(ref[5]) == pytest.approx(c.speed / c.radius) and ref[0] == pytest.approx(c.speed)
    for _ in range(5):
        obs, r, te, tr, info = env.step(env.action_space.high)
    np.testing.assert_allclose(obs[4:10], info["state"][0:6])
    np.testing.assert_allclose(obs[12:12 + n], info["state"][12:12 + n])     # first-order thrust states
    assert r < 0


def test_spaces_follow_the_vehicle(rov):
    env = StationKeepingEnv(action="tau")
    lo, hi = rov.allocator.capacity(rov.channels.dofs)
    np.testing.assert_allclose(env.action_space.low, lo)
    np.testing.assert_allclose(env.action_space.high, hi)
    # the uncontrolled DOFs get zero force
    tau, demand = env.core.commands(np.ones((1, rov.channels.n)))
    assert tau.shape == (1, 6) and (tau[0, list(rov.channels.uncontrolled)] == 0).all()
    env = StationKeepingEnv(vehicle="bluerov2_heavy")
    assert env.action_space.shape == (8,) and env.observation_space.shape == (20,)
    np.testing.assert_allclose(env.action_space.low, env.vehicle.allocation.f_min)


def test_randomisation_draws_per_episode_and_reports_it(rov):
    from rovlab.gym._core import current_limit_table

    env = StationKeepingEnv(randomize={"rigid_body.mass": ("uniform", 0.8, 1.2),
                                       "scenario.current_fraction": ("uniform", 0.9, 1.0)})
    masses, speeds = set(), []
    for s in range(4):
        obs, info = env.reset(seed=s)
        m = env.episode_vehicle.spec.rigid_body.mass
        masses.add(m)
        assert info["randomized"]["rigid_body.mass"] == m
        assert info["randomized"]["rigid_body.buoyancy"] == pytest.approx(m / rov.spec.rigid_body.mass * 1110.5)
        speeds.append(np.linalg.norm(info["current"]))
    assert len(masses) == 4 and all(80 < m < 140 for m in masses)
    lim = current_limit_table(rov)
    assert all(0.9 * lim.min() - 1e-9 <= s <= lim.max() for s in speeds)
    # a fixed current speed, and no current at all
    env = StationKeepingEnv(randomize={"scenario.current_fraction": None, "scenario.current_speed": 0.05})
    assert np.linalg.norm(env.reset(seed=0)[1]["current"]) == pytest.approx(0.05)
    env = StationKeepingEnv(randomize={"scenario.current_fraction": 0.0})
    assert not env.reset(seed=0)[1]["current"].any()


def test_tether_drift_ramps_per_episode_as_a_scenario_ramps(rov):
    """The boat drifts over each episode's own clock exactly as Scenario(boat_drift, drift_time)
    drifts over a run: an env episode started after others equals a plant run from t = 0."""
    from rovlab.sim.batch import BatchPlant
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.tether import with_tether

    kw = dict(randomize={"scenario.current_fraction": 0.0, "scenario.boat_drift": 20.0,
                         "scenario.boat_drift_direction": 0.0, "scenario.drift_time": 5.0},
              setpoint_range=(0, 0, 0, 0), start_heading_range=0.0, episode_seconds=2.0)
    envs = StationKeepingVectorEnv(1, tether=True, **kw)
    envs.reset(seed=0)
    for _ in range(41):                      # one episode and the reset step
        envs.step(np.zeros((1, 4)))
    plant = BatchPlant([with_tether(rov)], Scenario(duration=0.05, dt=0.05, controller_dt=0.05, tether=True,
                                                    boat_drift=(20.0, 0.0), drift_time=5.0))
    for _ in range(30):
        _, _, _, _, info = envs.step(np.zeros((1, 4)))
        X = plant.step(np.zeros((1, 4)))
    np.testing.assert_allclose(info["state"], X, rtol=0, atol=1e-12)
    assert X[0, 8] > 0.05                    # the cable pulls


@pytest.mark.parametrize("kw, match", [
    ({"vehicle": "no_such_vehicle.toml"}, "vehicle = 'no_such_vehicle.toml'"),
    ({"vehicle": 3}, "vehicle = 3"),
    ({"action": "force"}, "action = 'force'"),
    ({"control_dt": -0.1}, "control_dt = -0.1"),
    ({"control_dt": 1.0}, "control_dt = 1 s"),
    ({"substeps": 0}, "substeps = 0"),
    ({"episode_seconds": 1.01}, "episode_seconds = 1.01"),
    ({"max_distance": 0}, "max_distance = 0"),
    ({"max_tilt": 2.0}, "max_tilt = 2.0"),
    ({"max_tilt": np.float64(2.0)}, r"max_tilt = 2.0 rad"),  # the value, not np.float64(2.0)
    ({"setpoint_range": (1, 1)}, "setpoint_range"),
    ({"tether": "yes"}, "tether = 'yes'"),
    ({"reward_weights": {"pos": 1.0}}, r"reward_weights\['pos'\]"),
    ({"reward_weights": {"effort": -1.0}}, r"reward_weights\['effort'\]"),
    ({"randomize": {"rigid_body.mas": ("uniform", 0.8, 1.2)}}, r"randomize\['rigid_body.mas'\]"),
    ({"randomize": {"rigid_body.mass": ("gauss", 1, 2)}}, r"randomize\['rigid_body.mass'\].*gauss"),
    ({"randomize": {"scenario.boat_drift": 5.0}}, "tether=True"),
    ({"randomize": {"scenario.current_fraction": ("normal", 0.5, 1.0)}}, "negative fraction"),
    ({"randomize": [1]}, "randomize = \\[1\\]"),
    ({"vehicle_pool": 4}, "randomize draws no vehicle field"),
    ({"vehicle_pool": 0, "randomize": {"rigid_body.mass": 1.1}}, "vehicle_pool = 0"),
    ({"render_mode": "human"}, "render_mode = 'human'"),
    ({"radius": -1.0}, "radius = -1.0"),
])
def test_bad_arguments_name_the_argument(kw, match):
    cls = TrackingEnv if "radius" in kw else StationKeepingEnv
    with pytest.raises(InputError, match=match):
        cls(**kw)


def test_bad_vector_arguments_and_calls():
    with pytest.raises(InputError, match="num_envs = 0"):
        StationKeepingVectorEnv(0)
    with pytest.raises(InputError, match="autoreset_mode = 'Sometimes'"):
        StationKeepingVectorEnv(2, autoreset_mode="Sometimes")
    envs = StationKeepingVectorEnv(2)
    with pytest.raises(InputError, match="call reset"):
        envs.step(np.zeros((2, 4)))
    envs.reset(seed=0)
    with pytest.raises(InputError, match=r"action of shape \(3, 4\)"):
        envs.step(np.zeros((3, 4)))
    with pytest.raises(InputError, match="seed"):
        envs.reset(seed=[1, 2, 3])
    with pytest.raises(InputError, match="unknown option"):
        envs.reset(options={"setpoint": 1})
    env = StationKeepingEnv()
    with pytest.raises(InputError, match="call reset"):
        env.step(np.zeros(4))
    env.reset()
    with pytest.raises(InputError, match=r"action of shape \(3,\)"):
        env.step(np.zeros(3))


def test_bench_returns_the_figures():
    from rovlab.gym.bench import vector_steps_per_second

    out = vector_steps_per_second(num_envs=16, steps=20)
    assert out["num_envs"] == 16 and out["steps"] == 20 and out["env_steps_per_second"] > 0
    assert out["plant_steps_per_second"] > 0 and out["dt"] == out["control_dt"] == 0.05
    with pytest.raises(InputError, match="env_id"):
        vector_steps_per_second(num_envs=2, steps=1, env_id="CartPole-v1")


def test_a_current_speed_given_replaces_the_tasks_current_fraction():
    """docs/gym.md section 7: a key given replaces the task's default draw; the current's speed
    and its fraction of the limit are one draw spelled two ways (both given: refused)."""
    env = gymnasium.make("rovlab/StationKeeping-v0", randomize={"scenario.current_speed": ("uniform", 0.0, 0.05)})
    core = env.unwrapped._core
    assert "current_fraction" not in core.randomization.scenario and "current_speed" in core.randomization.scenario
    env.reset(seed=3)
    with pytest.raises(InputError, match="not both"):
        gymnasium.make("rovlab/StationKeeping-v0",
                       randomize={"scenario.current_speed": 0.05, "scenario.current_fraction": 0.1})


def test_an_mpc_is_a_baseline_policy_too():
    """ControllerPolicy copies its controller: an MPC's DAQP workspace rebuilds itself."""
    env = gymnasium.make("rovlab/StationKeeping-v0")
    policy = ControllerPolicy(env, "mpc-velocity")
    obs, info = env.reset(seed=0)
    action = policy(obs, info)
    assert np.isfinite(action).all() and np.shape(action) == env.action_space.shape
