"""``rovlab bench batch``: the batched closed loop against the single one and a numpy batch.

Case (issue 13): B readings of the RRC ROV II (mass, damping and added mass within +-20 %), each
with paper 001's PD gains of ``rovlab bench sim`` (no reference model), first-order thrusters and
the tether fit with a boat drift, 10 s at 100 Hz (RK4, the controller sampled every step).  Side by
side in one process, in vehicle-steps per second (one RK4 step of one vehicle with its control):

* rovlab's batched loop (`rovlab.sim.batch.simulate_batch`) on every core numba is allowed
  (``NUMBA_NUM_THREADS``), and the same batch with the `pd` preset's reference model in front;
* rovlab's single loop (`rovlab.sim.simulate`) run vehicle after vehicle on a few of them;
* the vector environment of ``rovlab/StationKeeping-v0`` on the same number of vehicles (random
  actions, autoresets included; `rovlab.gym.bench`), when gymnasium is installed;
* the same batch in plain vectorised numpy (`rovlab.model.numpy_reference.numpy_rk4_batch`: the
  model and the PD over arrays with a vehicle axis, what a numpy user writes), over fewer
  steps; how far its trajectories are from rovlab's is measured, not assumed;
* the constrained MPC of the first 64 vehicles batched in numpy (`mpc_batch`) against the same
  vehicles one by one in `simulate`.

The first batched call (JIT compilation or loading numba's cache) is reported separately.
"""

from __future__ import annotations

import time

import numpy as np


def _vehicles(B: int, seed: int = 0):
    from rovlab.model.vehicle import Vehicle
    from rovlab.sim.tether import with_tether

    base = Vehicle.from_file()
    rng = np.random.default_rng(seed)
    s = base.spec
    rb = s.rigid_body
    # a few distinct readings, repeated: designing 1000 vehicles would time the design, not the loop
    distinct = []
    for _ in range(min(B, 16)):
        f = rng.uniform(0.8, 1.2)
        distinct.append(with_tether(base.with_fields({
            "rigid_body.mass": rb.mass * f, "rigid_body.weight": rb.weight * f, "rigid_body.buoyancy": rb.buoyancy * f,
            "damping.linear": [x * rng.uniform(0.8, 1.2) for x in s.damping.linear],
            "added_mass.diagonal": [x * rng.uniform(0.8, 1.2) for x in s.added_mass.diagonal]})))
    return [distinct[k % len(distinct)] for k in range(B)]


def _numpy_params(vs):
    p = [v.params for v in vs]
    st = lambda f: np.stack([np.asarray(getattr(q, f), float) for q in p])  # noqa: E731
    return {"M": st("M"), "Minv": st("Minv"), "T": st("T"), "Dl": st("Dl"), "Dq": st("Dq"),
            "W": np.array([q.W for q in p]), "B": np.array([q.B for q in p]), "r_G": st("r_G"), "r_B": st("r_B"),
            "r_att": st("r_att"), "f_min": st("f_min"), "f_max": st("f_max"), "tau_T": st("tp")[:, :, 0],
            "k": st("tp")[:, :, 1], "tC": st("tC"), "tDx": st("tDx"), "tDy": st("tDy"),
            "tether": np.array([q.tether_on == 1 for q in p])}


def run(vehicles: int = 1024, seconds: float = 10.0, repeat: int = 3, single: int = 8,
        numpy_steps: int = 100, mpc_vehicles: int = 64) -> dict:
    """Vehicle-steps per second of the batched loop, the single loop and a numpy batch (module
    docstring)."""
    from numba import get_num_threads

    from rovlab.bench.sim import BENCH_PD
    from rovlab.model.numpy_reference import numpy_rk4_batch
    from rovlab.presets import design_controller
    from rovlab.sim.batch import simulate_batch
    from rovlab.sim.scenario import station_keeping_step
    from rovlab.sim.simulate import simulate

    vs = _vehicles(vehicles)
    designs = {}
    for v in vs:
        if id(v) not in designs:
            designs[id(v)] = (design_controller(v, "pd", params=BENCH_PD), design_controller(v, "pd"))
    plain = [designs[id(v)][0].controller for v in vs]
    refd = [designs[id(v)][1].controller for v in vs]
    sc = station_keeping_step(duration=seconds, dt=0.01, controller_dt=0.01, tether=True, boat_drift=(5.0, 5.0),
                              drift_time=0.0)
    n = sc.n_steps
    rec = max(1, n // 10)
    t0 = time.perf_counter()
    simulate_batch(vs[:8], plain[:8], sc, record_every=rec)
    first = time.perf_counter() - t0

    def timed(ctrls):
        ts = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = simulate_batch(vs, ctrls, sc, record_every=rec)
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts)), res

    t_plain, res = timed(plain)
    t_ref, _ = timed(refd)
    out = {"case": f"{vehicles} RRC ROV II readings (+-20 % mass, damping, added mass), PD (paper 001 gains), "
                   f"first-order thrusters, tether fit, {seconds:g} s at 100 Hz, RK4",
           "vehicles": vehicles, "steps": n, "threads": get_num_threads(), "compile_s": first,
           "batched_vehicle_steps_per_s": vehicles * n / t_plain,
           "batched_reference_model_vehicle_steps_per_s": vehicles * n / t_ref,
           "batched_seconds": t_plain, "peers": {}}

    # the single loop, vehicle after vehicle (its first call outside the timing)
    k = min(single, vehicles)
    simulate(vs[0], plain[0], sc, record_every=rec)
    t0 = time.perf_counter()
    for b in range(k):
        simulate(vs[b], plain[b], sc, record_every=rec)
    out["peers"]["rovlab-single"] = k * n / (time.perf_counter() - t0)

    # numpy, vectorised over the batch, over the first numpy_steps steps
    P = _numpy_params(vs)
    Kp = np.stack([designs[id(v)][0].design.params_["Kp"] for v in vs])
    Kd = np.stack([designs[id(v)][0].design.params_["Kd"] for v in vs])
    T_pinv = np.stack([v.allocator.pseudo_inverse for v in vs])
    X0 = np.zeros((vehicles, vs[0].n_states))
    REF = np.repeat(sc.references(X0[0])[-1][None], vehicles, 0)
    D = np.repeat(sc.disturbances()[0][None], vehicles, 0)
    m = min(numpy_steps, n)
    t0 = time.perf_counter()
    Xn = numpy_rk4_batch(X0, P, T_pinv, Kp, Kd, REF, D, sc.dt, m, record_every=m)
    out["peers"]["numpy-vectorised"] = vehicles * m / (time.perf_counter() - t0)
    out["numpy_steps"] = m
    # rovlab's state at step m, from a batch recording it
    r_m = simulate_batch(vs, plain, sc, record_every=m)
    Xr = r_m.dataset["state"].values[:, 1, :12]
    out["max_abs_state_diff"] = {"numpy-vectorised": float(np.abs(Xr - Xn[-1][:, :12]).max())}
    rate = out["batched_vehicle_steps_per_s"]
    out["ratios"] = {k_: rate / val for k_, val in out["peers"].items()}
    out["diverged"] = int(res.diverged.sum())
    out["vector_env"] = vector_env(vehicles)
    out["mpc"] = mpc_batch(vs[:mpc_vehicles], seconds)
    return out


def mpc_batch(vs, seconds: float) -> dict:
    """The constrained MPC (paper 000's velocity MPC, DAQP) batched in numpy
    (`rovlab.sim.batch_lockstep`) against the same vehicles run one after the other by
    `simulate`, in vehicle-steps per second; the records compared."""
    from rovlab.presets import design_controller
    from rovlab.sim.batch import simulate_batch
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.simulate import simulate

    B = len(vs)
    cs = [design_controller(v, "mpc-velocity", dt=0.01).controller for v in vs]
    # a velocity step of 0.1 m/s in surge and sway, 0.05 m/s in heave: the rate bounds bind at first
    sc = Scenario(duration=seconds, dt=0.01, controller_dt=0.01, nu_ref=(0.1, 0.1, 0.05, 0.0, 0.0, 0.0),
                  current=(0.1, 0.785, 0.785), name="bench-mpc")
    n = sc.n_steps
    simulate_batch(vs[:2], cs[:2], sc)                     # loads the compiled model
    t0 = time.perf_counter()
    br = simulate_batch(vs, cs, sc)
    t_batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    singles = [simulate(v, c, sc) for v, c in zip(vs, cs)]
    t_single = time.perf_counter() - t0
    diff = max(float(np.abs(r.groups["state"].values - br.result(b).groups["state"].values).max())
               for b, r in enumerate(singles))
    return {"case": f"{B} RRC ROV II readings, mpc-velocity (decentralized Laguerre MPC, DAQP, rate and amplitude "
                    f"bounds), a velocity step, {seconds:g} s at 100 Hz under a current", "vehicles": B,
            "batched_vehicle_steps_per_s": B * n / t_batch, "single_vehicle_steps_per_s": B * n / t_single,
            "ratio": t_single / t_batch, "max_abs_state_diff": diff}


def vector_env(num_envs: int, steps: int = 600) -> dict:
    """Steps per second of ``rovlab/StationKeeping-v0``'s vector environment (`rovlab.gym.bench`),
    or why it was not measured (gymnasium is the optional extra ``rovlab[gym]``)."""
    from importlib.util import find_spec

    if find_spec("gymnasium") is None:
        return {"measured": False, "why": 'gymnasium is not installed (pip install "rovlab[gym]")'}
    from rovlab.gym.bench import vector_steps_per_second

    return {"measured": True, **vector_steps_per_second(num_envs=num_envs, steps=steps)}
