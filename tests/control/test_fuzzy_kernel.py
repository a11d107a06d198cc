"""The compiled fuzzy PD (`fuzzy_kernel_step`) reproduces `FuzzyPDController.step`."""

import numpy as np
import pytest

from rovlab.control.fuzzy import (FuzzyPDController, FuzzyPDDesign, fuzzy_kernel_sizes,
                                  fuzzy_kernel_step)

TOL = 1e-12


def _law(controller, cls=FuzzyPDController):
    """The channel law inside a vehicle controller (ReferenceFiltered -> BodyFrameChannels -> law)."""
    c = controller
    while not isinstance(c, cls):
        c = c.inner
    return c


def _vehicle_law(vehicle_name, params=None):
    from rovlab.presets import design_controller

    if vehicle_name == "default":
        from rovlab.model.vehicle import Vehicle

        vehicle = Vehicle.from_file()
    else:
        from vehicle_family import family_vehicle

        vehicle = family_vehicle(vehicle_name)
    return _law(design_controller(vehicle, "fuzzy", params=params).controller)


def _memory(law):
    d = law._diff
    return np.concatenate([law._I, d._prev, d._d, [1.0 if d._started else 0.0]])


def _samples(law, N, rng):
    """(y, r, ydot): errors and rates from deep inside the universes to far beyond them (in
    units of 1/Ke, 1/Kde), a reference that holds, drifts and jumps, and the vehicle's y = 0
    for a third of the run."""
    n = law.n
    y = rng.normal(size=(N, n)) * 10.0 ** rng.uniform(-3.0, 1.0, size=(N, n)) / law.Ke
    y[: N // 3] = 0.0
    step = rng.normal(size=(N, n)) * 10.0 ** rng.uniform(-4.0, 0.5, size=(N, n)) / law.Ke
    step[rng.uniform(size=(N, n)) < 0.3] = 0.0
    r = np.cumsum(step, axis=0)
    ydot = rng.normal(size=(N, n)) * 10.0 ** rng.uniform(-3.0, 1.0, size=(N, n)) / law.Kde
    return y, r, ydot


def _compare(law, N=500, seed=0, reset_at=()):
    rng = np.random.default_rng(seed)
    y, r, ydot = _samples(law, N, rng)
    cpar = law.kernel_parameters()
    mem = law.kernel_memory()
    n_mem, n_par = fuzzy_kernel_sizes(law.n, law.grid.size)
    assert cpar.shape == (n_par,) and mem.shape == (n_mem,)
    assert int(cpar[2]) ** 2 == n_par - 6 - 9 * law.n          # the table size is derivable
    law.reset()
    out = np.empty(law.n)
    worst, edge = 0.0, 0
    for k in range(N):
        if k in reset_at:
            law.reset()
            mem[:] = law.kernel_memory()
        t = 0.01 * k
        u = law.step(t, y[k], r[k], ydot[k])
        fuzzy_kernel_step(t, y[k], r[k], ydot[k], mem, cpar, out)
        d = np.max(np.abs(out - u) / np.maximum(1.0, np.abs(u)))
        assert d <= TOL, (k, u, out)
        worst = max(worst, d)
        edge += int(np.any(np.abs(law.Ke * (r[k] - y[k])) > 1.0))
        ref_mem = _memory(law)
        np.testing.assert_allclose(mem, ref_mem, rtol=TOL, atol=TOL * max(1.0, np.max(np.abs(ref_mem))))
    return worst, edge


@pytest.mark.parametrize("vehicle, params", [
    ("default", None),
    ("default", {"Ki": 0.0}),
    ("heavy8", None),
    ("heavy8", {"Ki": 0.0}),
])
def test_compiled_step_reproduces_python_step_on_vehicle_designs(vehicle, params):
    law = _vehicle_law(vehicle, params)
    assert law.measurement_rate
    worst, edge = _compare(law)
    assert worst == 0.0                       # the same operations in the same order
    assert edge > 50                          # the samples do leave the error universe
    if law._has_i:
        assert np.any(law._I != 0.0)


def test_unbounded_integral_filtered_rate_and_derivative_on_measurement():
    # I_max inf (inf in cpar), a filtered rate of r (Tf > 0), an odd resolution grid, one
    # channel without integral gain
    law = FuzzyPDDesign(Ke=[2.0, 0.5, 1.0], Kde=[0.5, 0.2, 1.0], Ku=[10.0, 3.0, 1.0], dt=0.01,
                        Ki=[1.5, 0.0, 0.2], Tf=[0.05, 0.0, 0.2], resolution=161,
                        measurement_rate=True).design(3).controller_
    assert np.all(np.isinf(law.kernel_parameters()[6 + 4 * 3:6 + 5 * 3]))
    assert _compare(law, seed=3)[0] == 0.0
    # derivative on the measurement: de = -ydot, no filter
    law = FuzzyPDDesign(Ke=1.0, Kde=0.3, Ku=5.0, dt=0.01, derivative_on="measurement", Ki=0.5,
                        I_max=2.0, n_sets=7, resolution=121, measurement_rate=True).design(2).controller_
    assert _compare(law, seed=4)[0] == 0.0


def test_reset_from_kernel_memory():
    law = _vehicle_law("default")
    assert np.all(law.kernel_memory() == 0.0)
    worst, _ = _compare(law, seed=5, reset_at=(150, 151, 320))
    assert worst == 0.0
    # a compiled run from kernel_memory() after a Python run repeats the Python run from reset
    rng = np.random.default_rng(6)
    y, r, ydot = _samples(law, 50, rng)
    cpar, out = law.kernel_parameters(), np.empty(law.n)
    law.reset()
    ref = np.array([law.step(0.0, y[k], r[k], ydot[k]) for k in range(50)])
    mem = law.kernel_memory()
    for k in range(50):
        fuzzy_kernel_step(0.0, y[k], r[k], ydot[k], mem, cpar, out)
        assert np.array_equal(out, ref[k])
    # the first sample after reset takes no rate of a reference that starts away from zero
    law.reset()
    mem = law.kernel_memory()
    r0 = np.full(law.n, 3.0)
    fuzzy_kernel_step(0.0, np.zeros(law.n), r0, np.zeros(law.n), mem, cpar, out)
    np.testing.assert_array_equal(out, law.step(0.0, np.zeros(law.n), r0, np.zeros(law.n)))
    assert np.all(mem[2 * law.n:3 * law.n] == 0.0) and mem[3 * law.n] == 1.0


def test_uncovered_controllers_are_refused():
    law = FuzzyPDDesign(Ke=1.0, Kde=1.0, Ku=1.0, dt=0.01).design(1).controller_
    with pytest.raises(NotImplementedError, match="measurement_rate"):
        law.kernel_parameters()
