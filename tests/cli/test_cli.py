"""The rovlab command: outputs exist and parse, bad input exits 2 with one message."""

import json

import numpy as np
import pytest
import xarray as xr

from rovlab.cli import main
from rovlab.vehicles.spec import shipped_vehicle_path


def test_vehicle_show_json(capsys):
    assert main(["vehicle", "show", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["mass"] == 113.2 and d["weight"] == d["buoyancy"] == 1110.5
    M = np.array(d["M"])
    assert M.shape == (6, 6) and np.allclose(M, M.T)
    assert np.array(d["M_A"]).shape == (6, 6) and d["added_mass_derivatives"]["Y_vdot"] == -107.0
    assert np.array(d["thruster_matrix"]).shape == (6, 4) and d["thruster_matrix_rank"] == 4


def test_vehicle_show_table(capsys):
    assert main(["vehicle", "show", str(shipped_vehicle_path())]) == 0
    assert "RRC ROV II" in capsys.readouterr().out


@pytest.mark.parametrize("args, words", [
    (["vehicle", "show", "/no/such/file.toml"], "does not exist"),
    (["simulate", "--controller", "nonsense", "--out", "{out}"], "--controller"),
    (["simulate", "--setpoint", "1,2", "--out", "{out}"], "--setpoint"),
    (["simulate", "--current", "-1,0,0", "--out", "{out}"], "--current"),
    (["simulate", "--controller", "open-loop", "--out", "{out}"], "exactly one of"),
    (["simulate", "--dt", "0.01", "--controller-dt", "0.015", "--out", "{out}"], "controller_dt"),
    (["linearize", "--at", "moon", "--out", "{out}"], "--at"),
    (["linearize", "--inputs", "volts", "--out", "{out}"], "inputs"),
    (["linearize", "--at", "hover", "--current", "1,45,45", "--out", "{out}"], "--at current only"),
    (["linearize", "--nu0", "0.1,0,0,0,0,0", "--out", "{out}"], "--at velocity only"),
    (["simulate", "--duration", "0.004", "--out", "{out}"], "duration"),
    (["simulate", "--seed", "-1", "--noise", "0.1", "--out", "{out}"], "seed"),
    (["bench", "sim", "--peer-seconds", "0"], "--peer-seconds"),
    (["bench", "sim", "--repeat", "0"], "--repeat"),
])
def test_bad_input_exits_2_with_a_clear_message(tmp_path, capsys, args, words):
    out = tmp_path / "out"
    code = main([a.replace("{out}", str(out)) for a in args])
    err = capsys.readouterr().err
    assert code == 2 and words in err and "Traceback" not in err
    assert not out.exists()  # nothing half-written


def test_bad_vehicle_file_exits_2(tmp_path, capsys):
    p = tmp_path / "v.toml"
    p.write_text(shipped_vehicle_path().read_text().replace("mass = 113.2", "mass = 0"))
    assert main(["vehicle", "show", str(p)]) == 2
    err = capsys.readouterr().err
    assert str(p) in err.replace("\n", "") and "rigid_body.mass" in err


def test_simulate_pd_writes_results(tmp_path):
    out = tmp_path / "sim"
    assert main(["simulate", "--duration", "5", "--out", str(out)]) == 0
    for f in ("result.nc", "result.csv", "result.mat", "velocities.png", "pose.png", "thrust.png", "summary.json"):
        assert (out / f).exists(), f
    ds = xr.open_dataset(out / "result.nc", engine="h5netcdf")
    assert "state" in ds and ds.attrs["vehicle_name"] == "RRC ROV II"
    s = json.loads((out / "summary.json").read_text())
    assert s["max_abs_thrust"] <= 70.0


def test_simulate_open_loop_voltage(tmp_path):
    out = tmp_path / "ol"
    assert main(["simulate", "--controller", "open-loop", "--voltage", "40,40,0,0", "--duration", "3",
                 "--formats", "nc", "--out", str(out)]) == 0
    ds = xr.open_dataset(out / "result.nc", engine="h5netcdf")
    assert float(ds["state"].sel(state_signal="u")[-1]) > 0.3  # both surge thrusters forward


def test_linearize_writes_model_and_fig11(tmp_path):
    out = tmp_path / "lin"
    assert main(["linearize", "--at", "velocity", "--duration", "5", "--out", str(out)]) == 0
    d = json.loads((out / "linear_model.json").read_text())
    assert np.array(d["A"]).shape == (12, 12) and d["input_names"][0] == "tau_c1" and d["input_rank"] == 4
    assert (out / "linear_vs_nonlinear.png").exists()


def test_existing_output_survives_a_failed_run(tmp_path, capsys):
    out = tmp_path / "keep"
    out.mkdir()
    (out / "old.txt").write_text("old")
    assert main(["simulate", "--controller", "nonsense", "--out", str(out)]) == 2
    assert (out / "old.txt").read_text() == "old"


def test_help_and_usage_errors(capsys):
    assert main(["--help"]) == 0
    assert "simulate" in capsys.readouterr().out
    assert main(["simulate", "--bogus-option"]) == 2
    assert "No such option" in capsys.readouterr().err


def test_refuses_to_replace_a_folder_it_did_not_write(tmp_path, capsys):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    assert main(["simulate", "--duration", "1", "--out", str(out)]) == 2
    assert "did not write" in capsys.readouterr().err.replace("\n", " ")
    assert (out / "thesis.tex").read_text() == "precious"
    # but a folder rovlab wrote may be rewritten
    new = tmp_path / "run"
    assert main(["simulate", "--duration", "1", "--formats", "nc", "--out", str(new)]) == 0
    assert main(["simulate", "--duration", "1", "--formats", "csv", "--out", str(new)]) == 0
    assert (new / "result.csv").exists() and not (new / "result.nc").exists()


@pytest.mark.parametrize("out", [".", "/etc/passwd/x"])
def test_unusable_output_paths(tmp_path, capsys, monkeypatch, out):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "something.txt").write_text("x")
    assert main(["simulate", "--duration", "1", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "output folder" in err and "Traceback" not in err


def test_linearize_names_undamped_and_unstable_poles_instead_of_a_zero_rate():
    from rovlab.cli.model import pole_summary

    # a decaying pole, an undamped pair (a restoring moment with no linear damping), an
    # integrator and an unstable pole
    A = np.zeros((5, 5))
    A[0, 0] = -0.5
    A[1, 2], A[2, 1] = 2.0, -2.0
    A[4, 4] = 0.25
    assert pole_summary(A) == ("poles: slowest decaying pole 0.5 rad/s; 2 undamped at +-2 rad/s (no linear "
                               "damping there); 1 unstable (largest real part 0.25 rad/s); 1 at the origin")
    assert pole_summary(-np.eye(2)) == "poles: slowest decaying pole 1 rad/s"
