"""`Vehicle.with_fields`: another reading of a vehicle file's values, validated again."""

import numpy as np
import pytest

from rovlab.errors import VehicleFileError
from rovlab.model.vehicle import Vehicle
from rovlab.studies.parameters import is_paper_vehicle


def test_a_field_changes_and_nothing_else(rov):
    w = rov.with_fields({"thrusters.T3.position.2": 0.1, "tether.rov_depth": 150.0})
    assert w.spec.thrusters[2].position == [0.016, -0.293, 0.1] and w.spec.tether.rov_depth == 150.0
    a, b = rov.spec.model_dump(), w.spec.model_dump()
    a["thrusters"][2]["position"][2] = 0.1
    a["tether"]["rov_depth"] = 150.0
    assert a == b
    # the derived quantities follow: T3's roll and pitch moments change with its height
    dT = np.asarray(w.allocation.T) - np.asarray(rov.allocation.T)
    assert np.allclose(np.delete(dT, 2, axis=1), 0.0) and abs(dT[3, 2]) > 0.05
    assert w.sha256 != rov.sha256 and w.reading_of == rov.sha256
    assert is_paper_vehicle(w) and not is_paper_vehicle(Vehicle.from_file("bluerov2_heavy"))
    # a reading of a reading still knows the file
    assert w.with_fields({"tether.rov_depth": 120.0}).reading_of == rov.sha256
    # the same change twice is one identity
    assert rov.with_fields({"tether.rov_depth": 150.0}).sha256 == rov.with_fields({"tether.rov_depth": 150.0}).sha256


@pytest.mark.parametrize("changes, culprit", [
    ({"tether.rov_dept": 1.0}, "tether.rov_dept"),
    ({"thrusters.T9.position.2": 0.0}, "T9"),
    ({"thrusters.7.position.2": 0.0}, "index 7"),
    ({"tether.rov_depth": 400.0}, "cannot reach"),
    ({"rigid_body.mass": -1.0}, "rigid_body.mass"),
    ({"tether.length.x": 1.0}, "is a value"),
])
def test_bad_changes_name_the_field(rov, changes, culprit):
    with pytest.raises(VehicleFileError, match=culprit.replace(".", r"\.")):
        rov.with_fields(changes)
