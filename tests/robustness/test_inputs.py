"""Every input checked before work starts, each refusal naming its culprit: matrix files read by
one rule that never guesses, TOML / JSON inputs bounded in size and nesting, sweep and Monte Carlo
specs checked case by case against what they set, physically meaningless vehicles named by the
property that makes them so."""

from __future__ import annotations

import re
import textwrap

import pytest

from rovlab.errors import InputError, VehicleFileError

MIB = 2**20


# ------------------------------------------------------------------------------ matrix files
def _matrix(tmp_path, name, text):
    from rovlab.coupling.matrix_file import read_gain_matrix

    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return read_gain_matrix, p


@pytest.mark.parametrize("name, text, culprit", [
    # a typo in a first cell is not taken for a label column: row 2's number is refused
    ("typo.csv", "l,2\n3,4\n", r"row 2, column 1: '3' is a number where the rows hold their output's label"),
    # a first row of labels and numbers is neither a header nor data: the cell is named
    ("mixed.csv", ",1,tau2\nx,1,2\ny,3,4\n", r"row 1, column 3: 'tau2' is not a number; row 1 mixes labels"),
    ("mixed2.csv", "1,2,x\n3,4,5\n6,7,8\n", r"row 1, column 3: 'x'.*neither a header"),
    # complex numbers in spellings rovlab does not read are named as such, with the cell
    ("jfirst.csv", "3+j4,1\n2,1\n", r"row 1, column 1: '3\+j4' looks like a complex number"),
    ("star.csv", "1,3+4*i\n2,1\n", r"row 1, column 2: '3\+4\*i' looks like a complex number"),
    ("polar.csv", "5∠30,1\n2,1\n", r"row 1, column 1: '5∠30' looks like a complex number"),
    ("pairs.csv", "(1,2),(3,4)\n(5,6),(7,8)\n", r"row 1, column 1: '\(1' looks like half of a complex pair"),
    # whitespace-separated values are not squeezed into one number (was: "2 x 1")
    ("spaces.csv", "1 2\n3 4\n", r"row 1, column 1: '1 2' holds numbers separated by spaces"),
    ("comma.csv", "1,5;2,5\n3,5;4,5\n", r"row 1, column 1: '1,5' has a decimal comma; write 1.5"),
    # a header and nothing else (was: "ragged matrix: rows have [] columns")
    ("header.csv", ",a,b\n", r"has a header row \(a, b\) but no data rows"),
    ("header2.csv", "u1,u2\n", r"has a header row \(u1, u2\) but no data rows"),
    # a JSON matrix in a .txt file (was: "ragged matrix: rows have [] columns")
    ("gains.txt", '{"re": [[1, 2], [3, 4]]}', r"holds JSON, but its name ends in '.txt'.*rename it to gains.json"),
    # range: 1e308s overflow the scalings (was: "too many orders of magnitude"); 1e309 is inf
    ("huge.csv", "1e308,1e308\n1e308,1e308\n", r"row 1, column 1 is 1e\+308, beyond the range.*overflows float64"),
    ("inf.csv", "1e309,1\n1,1\n", r"row 1, column 1: '1e309' is beyond float64's range"),
    ("small.csv", "1e-200,1\n1,1\n", r"row 1, column 1 is 1e-200 in magnitude, below the range"),
    ("count.csv", ",a,b,c\nx,1,2\ny,3,4\n", r"the header \(row 1\) has 3 input labels \('a', 'b', 'c'\) for 2 value"),
    ("huge.json", '{"re": [[1e400, 1], [1, 1]]}', r"re: row 1, column 1: beyond float64's range"),
    ("text.json", '{"re": [["1+2j", 1], [1, 1]]}', r"row 1, column 1: '1\+2j' is not a number; JSON cells are numbers"),
])
def test_a_bad_matrix_file_names_the_cell_and_the_problem(tmp_path, name, text, culprit):
    read, p = _matrix(tmp_path, name, text)
    with pytest.raises(InputError) as info:
        read(p)
    msg = str(info.value)
    assert msg.startswith(str(p)) and re.search(culprit, msg), msg


@pytest.mark.parametrize("text, G, outs, ins", [
    ("1.0000 + 2.0000i,3\n4,5 - 1i\n", [[1 + 2j, 3], [4, 5 - 1j]], ("y1", "y2"), ("u1", "u2")),   # MATLAB
    ("i,j\n1,2i\n3,4\n", [[1, 2j], [3, 4]], ("y1", "y2"), ("i", "j")),      # labels i and j stay labels
    ("out,a,b\nx,1,2\ny,3,4\n", [[1, 2], [3, 4]], ("x", "y"), ("a", "b")),  # a labelled corner
    ("a,b\nx,1,2\ny,3,4\n", [[1, 2], [3, 4]], ("x", "y"), ("a", "b")),      # no corner cell
    ("1;2,5\n3;4\n".replace("2,5", "2.5"), [[1, 2.5], [3, 4]], ("y1", "y2"), ("u1", "u2")),
])
def test_the_spellings_rovlab_reads(tmp_path, text, G, outs, ins):
    import numpy as np

    read, p = _matrix(tmp_path, "g.csv", text)
    g = read(p)
    assert np.allclose(g.G, G) and g.output_labels == outs and g.input_labels == ins


def test_a_matrix_file_too_large_or_too_deep_is_refused_before_it_is_parsed(tmp_path):
    from rovlab.coupling.matrix_file import read_gain_matrix

    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:  # sparse: 17 MiB on paper, nothing on disk
        fh.truncate(17 * MIB)
    with pytest.raises(InputError, match=r"big.csv: the file is 17 MiB, larger than the 16 MiB"):
        read_gain_matrix(big)
    deep = tmp_path / "deep.json"
    deep.write_text('{"re": ' + "[" * 40 + "1" + "]" * 40 + "}")
    with pytest.raises(InputError, match=r"deep.json: line 1: nested more than 32 levels deep"):
        read_gain_matrix(deep)


# ------------------------------------------------------------------- TOML / JSON bounds
def test_nesting_and_size_bounds_of_the_shared_readers():
    from rovlab._validate import MAX_NESTING, load_json, load_toml

    ok = "x = " + "[" * MAX_NESTING + "]" * MAX_NESTING
    load_toml(ok)
    for text in ("x = " + "[" * 33 + "]" * 33, "x = " + "{a = " * 40 + "1" + "}" * 40, "x = " + "[" * 5000 + "]" * 5000):
        with pytest.raises(InputError, match=r"line 1: nested more than 32 levels deep"):
            load_toml(text)
    # dotted keys nest tables without brackets: the parsed data is checked too
    with pytest.raises(InputError, match=r"a\.a\.a.*nested more than 32 levels deep"):
        load_toml(".".join(["a"] * 40) + " = 1")
    # brackets in strings and comments do not count
    load_toml('x = "' + "[" * 100 + '"\n# ' + "{" * 100 + "\ny = '''\n" + "[" * 100 + "'''\n")
    with pytest.raises(InputError, match="nested more than 32"):
        load_json("[" * 2000 + "]" * 2000)  # json.loads raises RecursionError at about 1000
    load_json('["' + "[" * 100 + '"]')
    with pytest.raises(InputError, match="larger than the 16 MiB"):
        load_json(" " * (16 * MIB + 1))


def test_a_deeply_nested_or_huge_vehicle_file_is_refused_naming_the_file(tmp_path):
    from rovlab.model.vehicle import Vehicle
    from rovlab.vehicles.spec import shipped_vehicle_path

    text = shipped_vehicle_path().read_text()
    deep = tmp_path / "deep.toml"
    deep.write_text(text.replace("r_G = [0.0, 0.0, 0.0]", "r_G = " + "[" * 600 + "0.0" + "]" * 600))
    with pytest.raises(VehicleFileError, match=r"deep.toml: line \d+: nested more than 32 levels deep"):
        Vehicle.from_file(deep)  # was: RecursionError
    big = tmp_path / "big.toml"
    big.write_text(text + "\n# " + "x" * (16 * MIB) + "\n")
    with pytest.raises(VehicleFileError, match=r"big.toml: the file is 16 MiB, larger than the 16 MiB"):
        Vehicle.from_file(big)


def test_a_deeply_nested_scenario_file_is_refused_naming_the_file(tmp_path):
    from rovlab.sim.scenario import load_scenario

    p = tmp_path / "deep.json"
    p.write_text('{"eta_ref": ' + "[" * 3000 + "]" * 3000 + "}")
    with pytest.raises(InputError, match=r"deep.json: line 1: nested more than 32 levels deep"):
        load_scenario(str(p))  # was: RecursionError
    p = tmp_path / "deep.toml"
    p.write_text(".".join(["meta"] * 50) + " = 1\n")
    with pytest.raises(InputError, match=r"deep.toml: meta\.meta.*nested more than 32 levels"):
        load_scenario(str(p))


# ----------------------------------------------------------------------------- sweep specs
HEADER = 'controller = "{controller}"\ncontroller_dt = 0.05\n[scenario_overrides]\nduration = 3.0\n'


def _spec(tmp_path, body, controller="pid", name="s.toml"):
    p = tmp_path / name
    p.write_text(HEADER.format(controller=controller) + textwrap.dedent(body))
    return p


@pytest.mark.parametrize("controller, body, key, culprit", [
    # booleans and strings are not numbers, whatever the parameter
    ("pid", '[grid]\n"controller.Kp" = [true]\n', 'grid."controller.Kp"', r"value True: .*Kp = True: needs a number"),
    ("mpc", '[grid]\n"controller.N" = [true]\n', 'grid."controller.N"', r"value True: .*N = True: needs a whole number"),
    ("mpc", '[grid]\n"controller.R" = ["heavy"]\n', 'grid."controller.R"', r"value 'heavy': .*R = 'heavy': needs a finite number"),
    ("pid", '[grid]\n"scenario.duration" = [true]\n', 'grid."scenario.duration"',
     r"value True: scenario.duration: needs a finite number, got True"),
    ("pid", '[grid]\n"scenario.noise_std" = ["x"]\n', 'grid."scenario.noise_std"', r"value 'x': scenario.noise_std"),
    # values of the right kind outside the range the design accepts: refused now, not per case
    ("pid", '[grid]\n"controller.Kp" = [150, -10]\n', 'grid."controller.Kp"', r"value -10: .*Kp = -10: must be >= 0"),
    ("mpc", '[grid]\n"controller.N" = [0]\n', 'grid."controller.N"', r"value 0: .*N = 0: must be >= 1"),
    ("smc", '[grid]\n"controller.phi" = [0.0]\n', 'grid."controller.phi"', r"phi = 0.0: must be > 0"),
    ("pid", '[grid]\n"controller.Kp" = ["inf"]\n', 'grid."controller.Kp"', r"Kp = inf: needs finite numbers"),
    ("fuzzy", '[grid]\n"controller.n_sets" = [4]\n', 'grid."controller.n_sets"', r"n_sets = 4: needs an odd number"),
    ("pid", '[grid]\n"scenario.tether_model" = ["fit", "bogus"]\n', 'grid."scenario.tether_model"',
     r"value 'bogus': scenario.tether_model: 'bogus'; choose 'fit' or 'solver'"),
    ("pid", '[grid]\n"scenario.current_speed" = [-0.1]\n', 'grid."scenario.current_speed"',
     r"value -0.1: scenario.current: speed must be >= 0"),
    ("pid", '[grid]\n"vehicle.damping" = [0.0]\n', 'grid."vehicle.damping"', r"value 0.0 is not a finite number > 0"),
    # combinations: each case's values together
    ("pid", '[grid]\n"controller.umin" = [-10, 10]\n"controller.umax" = [5]\n', 'grid."controller.umin"',
     r"case c0001: .*umin = 10 and umax = 5: umin must be < umax"),
    ("pid", '[grid]\n"scenario.dt" = [0.01, 0.025]\n"scenario.controller_dt" = [0.05, 0.03]\n', 'grid."scenario.dt"',
     r"case c0003 \(scenario.dt = 0.025, scenario.controller_dt = 0.03\): scenario.controller_dt: 0.03 s must be "
     r"a whole multiple of dt = 0.025 s"),
    # drawn values: the case and the draw are named
    ("pid", '[monte_carlo]\nn = 50\nseed = 1\n"controller.Kp" = {normal = [100, 60]}\n', 'monte_carlo."controller.Kp"',
     r"case c00\d\d: value -[0-9.]+: controller 'pid': Kp = -[0-9.]+: must be >= 0"),
    ("pid", '[monte_carlo]\nn = 50\n"vehicle.added_mass" = {normal = [1.0, 2.0]}\n', 'monte_carlo."vehicle.added_mass"',
     r"case c00\d\d: value -[0-9.]+ is not a finite number > 0"),
    ("pid", '[monte_carlo]\nn = 5\n"scenario.duration" = {uniform = [2.0, 4.0]}\n', 'monte_carlo."scenario.duration"',
     r"case c0000 \(scenario.duration = [0-9.]+\): scenario.duration: [0-9.]+ s must be a whole"),
    # the record interval (s): a whole multiple of the case's step, as --record-every
    ("pid", 'record_every = 0.015\n[grid]\n"controller.Kp" = [100]\n', "scenario_overrides.record_every",
     r": record_every 0.015 s: must be a whole multiple of the step dt 0.01 s \(e.g. 0.02\)$"),
    ("pid", 'record_every = true\n[grid]\n"controller.Kp" = [100]\n', "scenario_overrides.record_every",
     r"record_every = True: must be a number of seconds > 0"),
    ("pid", 'record_every = -0.1\n[grid]\n"controller.Kp" = [100]\n', "scenario_overrides.record_every",
     r"record_every = -0.1: must be a number of seconds > 0"),
    ("pid", '[grid]\n"scenario.record_every" = [0.05, 0.025]\n', 'grid."scenario.record_every"',
     r"case c0001 \(scenario.record_every = 0.025\): record_every 0.025 s: must be a whole multiple of the step "
     r"dt 0.01 s"),
    ("pid", '[grid]\n"scenario.record_every" = ["1s"]\n', 'grid."scenario.record_every"',
     r"value '1s': scenario.record_every is a record interval in seconds"),
    ("pid", 'record_every = 0.04\n[grid]\n"scenario.dt" = [0.01, 0.05]\n', "scenario_overrides.record_every",
     r"case c0001 \(scenario.dt = 0.05\): record_every 0.04 s: must be a whole multiple of the step dt 0.05 s"),
    ("pid", '[monte_carlo]\nn = 5\n"scenario.record_every" = {uniform = [0.1, 0.2]}\n',
     'monte_carlo."scenario.record_every"',
     r"case c0000 \(scenario.record_every = [0-9.]+\): record_every [0-9.]+ s: must be a whole multiple"),
    # what the case's step cannot integrate: the perturbed vehicle's fastest mode
    ("pid", '[grid]\n"vehicle.damping" = [1.0, 1e6]\n', 'grid."vehicle.damping"',
     r"case c0001 \(vehicle.added_mass = 1.0, vehicle.damping = 1000000.0, scenario.dt = 0.01\): .*fastest mode"),
])
def test_every_case_is_checked_when_the_spec_is_read(tmp_path, controller, body, key, culprit):
    from rovlab.studies.sweep import load_sweep_spec

    p = _spec(tmp_path, body, controller)
    with pytest.raises(InputError) as info:
        load_sweep_spec(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: {key}: ") and re.search(culprit, msg), msg


def test_a_refused_spec_starts_no_cluster_and_writes_nothing(tmp_path, monkeypatch):
    from rovlab.studies.sweep import engine, run_sweep

    def no_cluster(*a, **k):
        raise AssertionError("a cluster was started for a spec that cannot run")

    monkeypatch.setattr(engine, "_dask_client", no_cluster)
    p = _spec(tmp_path, '[monte_carlo]\nn = 50\nseed = 1\n"controller.Kp" = {normal = [100, 60]}\n')
    with pytest.raises(InputError, match=r"Kp = -[0-9.]+: must be >= 0"):
        run_sweep(p, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_deeply_nested_or_huge_spec_is_refused(tmp_path):
    from rovlab.studies.sweep import load_sweep_spec

    p = _spec(tmp_path, "[grid]\n" + ".".join(["controller"] * 40) + " = [1]\n")
    with pytest.raises(InputError, match=r"s.toml: grid\.controller\.controller.*nested more than 32 levels"):
        load_sweep_spec(p)
    p = _spec(tmp_path, '[grid]\n"controller.Kp" = ' + "[" * 100 + "1" + "]" * 100 + "\n", name="b.toml")
    with pytest.raises(InputError, match=r"b.toml: line 6: nested more than 32 levels deep"):
        load_sweep_spec(p)


def test_a_good_spec_still_loads_and_keeps_its_cases(tmp_path):
    from rovlab.studies.sweep import load_sweep_spec

    s = load_sweep_spec(_spec(tmp_path, '[grid]\n"controller.Kp" = [100, 200]\nscenario.current_speed = [0.0, 0.1]\n'))
    assert [c.params for c in s.cases()][1] == {"controller.Kp": 100, "scenario.current_speed": 0.1}
    sc = s.case_scenario(s.cases()[1].params)
    assert sc.current[0] == 0.1 and sc.current[1:] == s.base_scenario().current[1:]


# ------------------------------------------------------------------- meaningless vehicles
def _vehicle_text(**rigid_body) -> str:
    from rovlab.vehicles.spec import shipped_vehicle_path

    text = shipped_vehicle_path().read_text()
    for k, v in rigid_body.items():
        text = re.sub(rf"^{k} = .*$", f"{k} = {v!r}", text, count=1, flags=re.M)
    return text


def test_a_gram_vehicle_is_refused_naming_mass_inertia_and_thrust(tmp_path):
    from rovlab.model.vehicle import Vehicle

    p = tmp_path / "gram.toml"
    # a mass typed in tonnes (or a dropped exponent): 1e-3 kg with a full-size vehicle's inertia and thrusters
    p.write_text(_vehicle_text(mass=1e-3, weight=9.81e-3, buoyancy=9.81e-3))
    with pytest.raises(VehicleFileError) as info:
        Vehicle.from_file(p)
    msg = str(info.value)
    assert str(p) in msg
    assert re.search(r"rigid_body.mass = 0.001 kg with principal moments of inertia up to 9.6 kg m\^2 is a radius "
                     r"of gyration of 98 m", msg), msg
    assert re.search(r"thrust-to-weight ratio 2.85e\+04: the thrusters' 280 N", msg), msg


def _heavy_scaled(mass: float) -> str:
    """The shipped BlueROV2 Heavy at ``mass`` kg as a user scaling it down would write it: mass,
    buoyancy, inertia, added mass, damping and thrust limits by the mass ratio, lengths kept."""
    from rovlab.vehicles.spec import shipped_vehicle_path

    text = shipped_vehicle_path("bluerov2_heavy").read_text()
    f = mass / 13.5

    def scaled(m):
        return ", ".join(f"{float(x) * f:.6g}" for x in m.group(2).split(","))

    text = text.replace("mass = 13.5", f"mass = {mass!r}").replace("buoyancy = 131.588 ", f"buoyancy = {131.588 * f:.6g} ")
    for k in ("Ixx", "Iyy", "Izz", "max_thrust", "max_reverse_thrust"):
        text = re.sub(rf"^({k}) = ([0-9.]+)", lambda m: f"{m.group(1)} = {float(m.group(2)) * f:.6g}", text, flags=re.M)
    for k in ("diagonal", "linear", "quadratic"):
        text = re.sub(rf"^({k}) = \[([^\]]+)\]", lambda m: f"{m.group(1)} = [{scaled(m)}]", text, flags=re.M)
    return text


def test_a_one_gram_vehicle_scaled_throughout_is_designed_and_run(run, tmp_path):
    # issue 12 saw "a ValueError from a reshape" designing for a 1e-3 kg vehicle; a consistently
    # scaled one is a valid (if odd) vehicle: every controller is designed for it and it runs
    from rovlab.model.vehicle import Vehicle
    from rovlab.presets import CONTROLLERS, design_controller

    p = tmp_path / "gram.toml"
    p.write_text(_heavy_scaled(1e-3))
    v = Vehicle.from_file(p)
    assert v.spec.rigid_body.mass == 1e-3
    for name in CONTROLLERS:
        design_controller(v, name)
    r = run(["simulate", "--vehicle", str(p), "--controller", "mpc", "--duration", "2", "--formats", "csv",
             "--out", str(tmp_path / "sim")])
    assert r.code == 0 and "Traceback" not in r.err, r.err
    r = run(["analyze", "--vehicle", str(p), "--plant", "actuated", "--n-omega", "50", "--figures", "png",
             "--out", str(tmp_path / "an")])
    assert r.code == 0 and "Traceback" not in r.err, r.err


def test_a_one_gram_mass_left_with_the_full_size_buoyancy_names_both(tmp_path):
    from rovlab.model.vehicle import Vehicle
    from rovlab.vehicles.spec import shipped_vehicle_path

    p = tmp_path / "gram.toml"
    p.write_text(shipped_vehicle_path("bluerov2_heavy").read_text().replace("mass = 13.5", "mass = 1e-3"))
    with pytest.raises(VehicleFileError) as info:
        Vehicle.from_file(p)
    msg = str(info.value)
    # the weight was printed as "W = 0.0 N"
    assert "|W - B| = 131.6 N exceeds 10 % of W = 0.00982 N (rigid_body.buoyancy = 131.588 N, rigid_body.mass = " \
           "0.001 kg)" in msg, msg
    assert str(p) in msg


def test_inertia_that_no_rigid_body_has_is_refused(tmp_path):
    from rovlab.model.vehicle import Vehicle

    p = tmp_path / "flat.toml"
    p.write_text(_vehicle_text().replace("Izz = 9.590", "Izz = 19.0"))
    with pytest.raises(VehicleFileError, match=r"rigid_body.inertia: the principal moments .* break the triangle"):
        Vehicle.from_file(p)


def test_added_mass_far_beyond_the_displaced_water_is_refused(tmp_path):
    from rovlab.model.vehicle import Vehicle

    p = tmp_path / "am.toml"
    p.write_text(_vehicle_text().replace("diagonal = [6.0, 107.0, 107.0,", "diagonal = [6.0, 1.07e6, 107.0,"))
    with pytest.raises(VehicleFileError, match=r"am.toml: added_mass: 1.07e\+06 kg of added mass in sway is 9.45e\+03 "
                                               r"times the 113.2 kg of water the vehicle displaces"):
        Vehicle.from_file(p)


def test_a_mode_the_step_cannot_resolve_is_refused_before_the_run(rov):
    from rovlab.presets import design_controller
    from rovlab.sim.scenario import Scenario
    from rovlab.sim.simulate import check_step, simulate

    stiff = rov.perturbed(damping=1e4)  # roll damping 1e6 N m s/rad on 6 kg m^2: microseconds
    ctrl = design_controller(rov, "pd", params={"reference_model": False}).controller
    with pytest.raises(InputError) as info:
        simulate(stiff, ctrl, Scenario(duration=1.0))
    msg = str(info.value)
    assert re.search(r"RRC ROV II: its fastest mode \(mostly in p\) has a time scale of [0-9.e-]+ s, set by the "
                     r"damping and the restoring stiffness over the inertia in roll", msg), msg
    assert re.search(r"use dt <= [0-9.e-]+ s \(--dt\)", msg)
    m = check_step(rov, 0.01)  # the shipped vehicle is fine at its default step
    assert m.max_dt > 0.1
