"""Paper 000's velocity step on any vehicle, and a vehicle it cannot be derived for."""

import numpy as np
import pytest

from rovlab.errors import InputError
from rovlab.model.vehicle import Vehicle
from rovlab.studies.paper000 import velocity_setpoint


def test_a_vehicle_without_damping_is_named_not_an_infinite_setpoint():
    v = Vehicle.from_file("bluerov2_heavy")
    sp = velocity_setpoint(v)
    assert np.all(np.isfinite(sp)) and sp[0] > 0
    w = v.with_fields({"damping.linear": [0.0] * 6, "damping.quadratic": [0.0] * 6})
    with pytest.raises(InputError, match="damping.linear"):
        velocity_setpoint(w)
