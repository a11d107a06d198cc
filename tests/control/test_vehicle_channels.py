"""Channel controllers on the nonlinear vehicle through the body-frame adapter."""

import json

import numpy as np
import pytest

from rovlab.cli import main
from _rrc import rrc_design
from rovlab.control.vehicle_channels import BodyFrameChannels
from rovlab.presets import CONTROLLERS, VELOCITY_CONTROLLERS
from rovlab.metrics.performance import performance_metrics
from rovlab.sim.scenario import station_keeping_step
from rovlab.sim.simulate import simulate


def test_body_error_is_the_ned_error_seen_from_the_vehicle(rov):
    a = BodyFrameChannels(None, rov.channels)
    y = np.zeros(12)
    y[11] = np.pi / 2  # heading east: north is on the vehicle's port side (-y body)
    ref = np.zeros(12)
    ref[6] = 1.0  # one metre north
    eb = a.body_error(y, ref)
    assert np.allclose(eb[0:3], [0.0, -1.0, 0.0], atol=1e-12)
    ref[11] = -np.pi + np.deg2rad(10.0)  # heading error wraps: from +90 deg to -170 deg is a +100 deg turn
    assert a.body_error(y, ref)[5] == pytest.approx(np.deg2rad(100.0))


@pytest.mark.parametrize("name", [c for c in CONTROLLERS if c not in VELOCITY_CONTROLLERS])
def test_every_controller_holds_station_on_the_nonlinear_vehicle(rov, name):
    """The RRC ROV II study's designs (the gains reproduce uses) on the default step."""
    # the LQG/LTR inner loop recovers a fast target loop: it needs the 10 ms sample (the CLI's)
    dt = 0.01 if name == "pd-lqg-ltr" else 0.05
    c = rrc_design(rov, name, dt).controller
    r = simulate(rov, c, station_keeping_step(duration=60.0, controller_dt=dt))
    m = performance_metrics(r, rov)
    assert m["verdict"]["velocity_settled"] and m["constraint_violations"] == 0
    # the verdict is exactly its documented criterion
    vd = m["verdict"]
    assert m["stable"] == (vd["tilt_ok"] and vd["velocity_settled"] and vd["position_ok"] and vd["angles_ok"])
    assert m["max_abs_thrust"] <= 70.0 + 1e-9
    # the fuzzy PD has no integral action (paper 000's steady-state error); the others settle
    assert m["final_position_error"] < (0.05 if name == "fuzzy" else 0.08)


def test_simulate_writes_metrics(tmp_path):
    out = tmp_path / "smc"
    assert main(["simulate", "--controller", "smc", "--duration", "10", "--controller-dt", "0.05",
                 "--formats", "nc", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    for key in ("stable", "max_abs_thrust", "max_abs_thrust_rate", "two_norm", "inf_norm",
                "final_position_error", "constraint_violations"):
        assert key in m
    assert set(m["two_norm"]) == {"u", "v", "w", "p", "q", "r"}


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_runs_from_the_cli(tmp_path, name):
    out = tmp_path / name
    # the figures once (the same three plots for every controller); the data for all
    figures = "png" if name == "pd" else "none"
    assert main(["simulate", "--controller", name, "--duration", "5", "--formats", "nc", "--figures", figures,
                 "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["constraint_violations"] == 0 and m["max_abs_thrust"] <= 70.0
    assert (out / "thrust.png").exists() == (figures == "png") and not (out / "thrust.pdf").exists()
    if figures == "png":
        assert (out / "thrust.png").stat().st_size > 0


def test_scenario_presets_and_files(tmp_path):
    from rovlab.sim.scenario import PRESETS, load_scenario

    s = load_scenario("current", duration=10.0)
    assert s.duration == 10.0 and s.current[0] == PRESETS["current"]["current"][0]
    f = tmp_path / "sc.toml"
    f.write_text('duration = 5.0\neta_ref = [0.5, 0, 0, 0, 0, 0]\ntether = false\n')
    assert load_scenario(str(f)).eta_ref == (0.5, 0, 0, 0, 0, 0)
    f.write_text('duration = 5.0\nspeed = 3\n')
    out = tmp_path / "bad"
    assert main(["simulate", "--scenario", str(f), "--out", str(out)]) == 2
    assert not out.exists()
    f.write_text('duration = -1\n')
    with pytest.raises(Exception, match=r"sc.toml: scenario.duration"):
        load_scenario(str(f))


def test_a_scenario_file_keeps_its_values_unless_an_option_is_given(tmp_path):
    f = tmp_path / "sc.toml"
    f.write_text('duration = 2.0\ndt = 0.005\ncontroller_dt = 0.02\nseed = 7\n'
                 'noise_std = [0.001, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]\n')
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", str(f), "--formats", "nc", "--out", str(out)]) == 0
    sc = json.loads(json.loads((out / "summary.json").read_text())["provenance"]["scenario_json"])
    assert (sc["dt"], sc["controller_dt"], sc["seed"], sc["noise_std"][0]) == (0.005, 0.02, 7, 0.001)
    out2 = tmp_path / "run2"
    assert main(["simulate", "--scenario", str(f), "--seed", "3", "--formats", "nc", "--out", str(out2)]) == 0
    sc2 = json.loads(json.loads((out2 / "summary.json").read_text())["provenance"]["scenario_json"])
    assert sc2["seed"] == 3 and sc2["dt"] == 0.005


@pytest.mark.parametrize("line", ["duration = inf", 'x0 = "abc"', "eta_ref0 = [1, 2]", 'drift_time = "x"',
                                  'tether = "false"', "seed = 1.5", 'name = 7'])
def test_bad_scenario_fields_exit_2_with_the_field_named(tmp_path, line):
    f = tmp_path / "sc.toml"
    f.write_text(line + "\n")
    field = line.split(" ")[0]
    from rovlab.errors import InputError
    from rovlab.sim.scenario import load_scenario

    with pytest.raises(InputError, match=rf"sc.toml: .*{field}"):
        load_scenario(str(f))
    assert main(["simulate", "--scenario", str(f), "--out", str(tmp_path / "o")]) == 2


def test_the_velocity_mpc_tracks_a_velocity_set_point(rov):
    from rovlab.sim.scenario import Scenario

    c = rrc_design(rov, "mpc-velocity").controller
    r = simulate(rov, c, Scenario(duration=40.0, nu_ref=(0.08, 0.05, 0.0, 0.0, 0.0, 0.02)))
    m = performance_metrics(r, rov, loop="velocity")
    nu = r.groups["state"].values[-1, :6]
    assert m["stable"] and np.allclose(nu[[0, 1, 2, 5]], [0.08, 0.05, 0.0, 0.02], atol=2e-3)
    assert np.abs(r.groups["thrust_command"].values).max() <= 70.0 + 1e-9


@pytest.mark.parametrize("name", [c for c in CONTROLLERS if c not in VELOCITY_CONTROLLERS])
def test_every_controller_closes_a_stable_loop_on_the_linear_model(rov, name):
    """The vehicle's linear hover model (thrust in, first-order thruster states) under each
    controller, from a small pose offset (no saturation, SMC inside its layer): the loop decays,
    and its dominant poles, estimated from the response (Prony), are in the left half-plane."""
    import control

    from rovlab.linear.linearize import linearize

    from _poles import prony_poles

    dt = 0.01
    sys = linearize(rov, inputs="thrust", outputs="state", thruster_states=True).sys
    Gd = control.c2d(sys, dt, "zoh")
    c = rrc_design(rov, name, dt).controller
    c.reset()
    x = np.zeros(sys.nstates)
    x[6:12] = [0.05, -0.04, 0.03, 0.0, 0.0, 0.02]  # 5 cm, 4 cm, 3 cm, 0.02 rad off the set point
    ref = np.zeros(12)
    Tp = rov.allocation.T_pinv
    traj = []
    for k in range(int(60.0 / dt)):
        y = (Gd.C @ x)[:12]
        u = np.asarray(c.step(k * dt, y, ref), float)
        f = u if getattr(c, "output_kind", "tau_c") == "thrust" else Tp @ u
        assert np.all(np.abs(f) < 70.0), "the offset is small: the loop stays linear"
        x = Gd.A @ x + Gd.B @ f
        traj.append(y[6:12].copy())
    traj = np.array(traj)
    e0 = np.abs(traj[0]).max()
    assert np.abs(traj[-500:]).max() < 0.05 * e0  # settled to 5 % within 60 s
    poles = prony_poles(traj[:3000, 0] + traj[:3000, 1] + traj[:3000, 2], 4, dt)
    dominant = poles[np.argmax(poles.real)]
    assert dominant.real < 0
