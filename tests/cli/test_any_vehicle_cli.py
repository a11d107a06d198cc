"""The rovlab command on vehicles other than the RRC ROV II: the shipped BlueROV2 Heavy by name
and family vehicle files (tests/vehicle_family.py) a user would write."""

import json

import numpy as np
import pytest

from rovlab.cli import main
from vehicle_family import write_family_vehicle


@pytest.fixture(scope="module")
def mini3(tmp_path_factory):
    """Three thrusters: surge, heave and yaw only (no sway, roll or pitch)."""
    return write_family_vehicle("mini3", tmp_path_factory.mktemp("vehicles"))


def test_vehicle_show_names_the_controlled_dofs_and_what_the_rules_see(capsys, mini3):
    assert main(["vehicle", "show", "bluerov2_heavy", "--json"]) == 0
    c = json.loads(capsys.readouterr().out)["control"]
    assert c["controlled_dofs"] == ["x", "y", "z", "phi", "theta", "psi"] and c["uncontrolled_dofs"] == []
    assert c["allocation"] == "qp"
    assert all(c["usable_force"][n] <= c["force_max"][n] for n in c["controlled_dofs"])
    assert main(["vehicle", "show", str(mini3), "--json"]) == 0
    c = json.loads(capsys.readouterr().out)["control"]
    assert c["controlled_dofs"] == ["x", "z", "psi"] and c["uncontrolled_dofs"] == ["y", "phi", "theta"]
    assert len(c["bandwidths"]["position"]) == 3
    assert main(["vehicle", "show", str(mini3)]) == 0
    out = capsys.readouterr().out
    assert "not controlled" in out and "what the design rules see" in out


def test_simulate_the_heavy_by_name_with_set_parameters(tmp_path, capsys):
    out = tmp_path / "run"
    kp = [20.0, 20.0, 30.0, 2.0, 2.0, 3.0]
    assert main(["simulate", "--vehicle", "bluerov2_heavy", "--controller", "pid", "--set", f"Kp={json.dumps(kp)}",
                 "--set", "reference_model=true", "--duration", "30", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "stable:" in err
    d = json.loads((out / "design.json").read_text())
    assert d["controller"] == "pid" and d["given"]["Kp"] == kp and d["parameters"]["Kp"] == kp
    assert d["plant"]["channels"]["dofs"] == ["x", "y", "z", "phi", "theta", "psi"]
    # the rule filled what was not given, from this vehicle
    assert len(d["parameters"]["Ki"]) == 6 and all(k > 0 for k in d["parameters"]["Ki"])
    m = json.loads((out / "metrics.json").read_text())
    assert m["controlled_dofs"] == d["plant"]["channels"]["dofs"] and m["constraint_violations"] == 0


@pytest.mark.parametrize("item, words", [
    ("Kq=1", "Kq"),                 # unknown name: the message lists the valid ones
    ("Kp=[1,2]", "2 values for 6 controlled DOFs"),
    ("Kp=fast", "needs a number"),
    ("Kp", "NAME=VALUE"),
])
def test_bad_set_exits_2_naming_the_parameter(tmp_path, capsys, item, words):
    assert main(["simulate", "--vehicle", "bluerov2_heavy", "--controller", "pid", "--set", item,
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_simulate_an_underactuated_file_reports_the_unserved_set_point(tmp_path, capsys, mini3):
    out = tmp_path / "run"
    assert main(["simulate", "--vehicle", str(mini3), "--controller", "smc", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "asks for y" in err and "controls x, z, psi" in err
    m = json.loads((out / "metrics.json").read_text())
    assert m["unserved"] == ["y"] and m["stable"] is True


def test_analyze_and_linearize_the_heavy(tmp_path, capsys, mini3):
    assert main(["analyze", "--vehicle", "bluerov2_heavy", "--n-omega", "60", "--figures", "none",
                 "--out", str(tmp_path / "a")]) == 0
    assert not (tmp_path / "a" / "figures").exists()  # none drawn
    d = json.loads((tmp_path / "a" / "analysis.json").read_text())
    assert d["rank"] == 6 and "edmunds" in d
    assert main(["analyze", "--vehicle", str(mini3), "--plant", "actuated", "--n-omega", "60", "--figures", "none",
                 "--out", str(tmp_path / "b")]) == 0
    d = json.loads((tmp_path / "b" / "analysis.json").read_text())
    assert d["n"] == 3 and d["rank"] == 3
    assert main(["linearize", "--vehicle", "bluerov2_heavy", "--duration", "10", "--figures", "png",
                 "--out", str(tmp_path / "l")]) == 0
    lm = json.loads((tmp_path / "l" / "linear_model.json").read_text())
    assert np.array(lm["A"]).shape == (12, 12)
    assert (tmp_path / "l" / "linear_vs_nonlinear.png").exists()
    assert not (tmp_path / "l" / "linear_vs_nonlinear.pdf").exists()  # --figures png


def test_reproduce_runs_both_papers_on_a_three_thruster_vehicle(tmp_path, mini3):
    out = tmp_path / "rep"
    # PNG only: every figure is still drawn for this vehicle (a figure that fails is a stage error)
    assert main(["reproduce", "--quick", "--vehicle", str(mini3), "--figures", "png", "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert not res.get("errors")
    assert res["paper_vehicle"] is False and res["controlled_dofs"] == ["x", "z", "psi"]
    # on another vehicle the papers' numbers are not put beside rovlab's as if they applied
    text = (out / "REPRODUCTION.md").read_text()
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in text.splitlines()
            if line.startswith("| ") and not line.startswith("| quantity") and not line.startswith("| ---")]
    assert len(rows) > 50 and all(r[1] == "-" for r in rows if len(r) == 6)
    assert "actuated plant" in text   # the coupling stages say which plant and why
    pngs = list((out / "figures").rglob("*.png"))
    assert len(pngs) >= 10 and not list((out / "figures").rglob("*.pdf"))
    html = (out / "index.html").read_text()
    assert "<img" in html and ".pdf" not in html  # no link to a PDF that was not written


def test_a_current_beyond_the_thrust_is_named_before_the_run_and_flagged(tmp_path, capsys):
    # the RRC ROV II in a 1 m/s current: more than its thrusters have in surge, sway and yaw; it
    # is self-righting, so the run completes and is flagged
    out = tmp_path / "run"
    assert main(["simulate", "--controller", "pid", "--scenario", "current", "--current", "1,0,0",
                 "--duration", "20", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "note: holding the set point needs" in err and "in y (sway)" in err
    m = json.loads((out / "metrics.json").read_text())
    assert m["holding"]["problems"] and m["stable"] is False
    # the Heavy at 0.9 m/s (98 % of its surge thrust) pitches over: the error says why, not
    # "try a smaller time step"
    assert main(["simulate", "--vehicle", "bluerov2_heavy", "--controller", "pd", "--scenario", "current",
                 "--current", "0.9,0,0", "--setpoint", "0,0,0,0,0,0", "--duration", "20",
                 "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "cannot hold this set point" in err and "thrust in x" in err and "smaller time step" not in err
    assert not (tmp_path / "b").exists()
