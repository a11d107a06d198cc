import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402

from rovlab.model.vehicle import Vehicle


@pytest.fixture(scope="session")
def rov():
    """The shipped RRC ROV II with its default (first-order) thrusters."""
    return Vehicle.from_file()


@pytest.fixture(scope="session")
def rov_static(rov):
    return rov.with_thruster_model("static")


@pytest.fixture(scope="session")
def rov_variant():
    """A variant exercising what the shipped file leaves at zero: quadratic damping, a CG off the
    body origin, an off-centre tether attachment, W != B (heavy by 3 %)."""
    from rovlab.vehicles.spec import parse_vehicle, shipped_vehicle_path

    text = shipped_vehicle_path().read_text()
    text = text.replace("quadratic = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "quadratic = [120.0, 300.0, 280.0, 20.0, 25.0, 15.0]")
    text = text.replace("r_G = [0.0, 0.0, 0.0]", "r_G = [0.02, -0.01, 0.015]")
    text = text.replace("buoyancy = 1110.5", "buoyancy = 1077.0")
    text = text.replace("attachment = [0.0, 0.0, 0.0]", "attachment = [-0.3, 0.05, -0.2]")
    spec, sha = parse_vehicle(text, "variant")
    return Vehicle.from_spec(spec, sha, "variant")


@pytest.fixture(scope="session")
def quick_report_folder(tmp_path_factory):
    """One ``rovlab reproduce --quick --seed 3`` report per session (the command, exit 0),
    shared by tests/papers and tests/studies: every reader only reads it."""
    from rovlab.cli import main

    out = tmp_path_factory.mktemp("rep") / "quick"
    assert main(["reproduce", "--quick", "--seed", "3", "--out", str(out)]) == 0
    return out
