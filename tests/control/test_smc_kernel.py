"""The compiled sliding-mode law (`smc_kernel_step`) reproduces `SlidingModeController.step`."""

import numpy as np
import pytest

from rovlab.control.sliding_mode import (SlidingModeController, SlidingModeDesign, smc_kernel_sizes,
                                         smc_kernel_step)

TOL = 1e-12


def _law(controller, cls=SlidingModeController):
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
    return _law(design_controller(vehicle, "smc", params=params).controller)


def _samples(law, N, rng):
    """(y, r, ydot) sequences: the vehicle's y = 0 for a third, errors from deep inside the
    boundary layer to far beyond the saturation."""
    n = law.n
    scale = 10.0 ** rng.uniform(-4.0, 1.5, size=(N, n))
    y = rng.normal(size=(N, n)) * scale
    y[: N // 3] = 0.0
    r = rng.normal(size=(N, n)) * scale
    ydot = rng.normal(size=(N, n)) * 10.0 ** rng.uniform(-4.0, 1.0, size=(N, n))
    return y, r, ydot


def _compare(law, N=500, seed=0, mem=None, reset_at=()):
    rng = np.random.default_rng(seed)
    y, r, ydot = _samples(law, N, rng)
    cpar = law.kernel_parameters()
    mem = law.kernel_memory() if mem is None else mem
    n_mem, n_par = smc_kernel_sizes(law.n)
    assert cpar.shape == (n_par,) and mem.shape == (n_mem,)
    law.reset()
    out = np.empty(law.n)
    worst, saturated = 0.0, 0
    for k in range(N):
        if k in reset_at:
            law.reset()
            mem[:] = law.kernel_memory()
        t = 0.01 * k
        u = law.step(t, y[k], r[k], ydot[k])
        smc_kernel_step(t, y[k], r[k], ydot[k], mem, cpar, out)
        d = np.max(np.abs(out - u) / np.maximum(1.0, np.abs(u)))
        assert d <= TOL, (k, u, out)
        worst = max(worst, d)
        saturated += int(np.any(np.abs(u) >= law.umax))
        np.testing.assert_allclose(mem, law._z, rtol=TOL, atol=TOL * max(1.0, np.max(np.abs(law._z))))
    return worst, saturated


@pytest.mark.parametrize("vehicle, params", [
    ("default", None),
    ("default", {"integral": False}),
    ("default", {"Kd": 50.0}),
    ("heavy8", None),
    ("heavy8", {"integral": False}),
])
def test_compiled_step_reproduces_python_step_on_vehicle_designs(vehicle, params):
    law = _vehicle_law(vehicle, params)
    assert law.measurement_rate and law.model is None
    worst, saturated = _compare(law)
    assert worst == 0.0                       # the same operations in the same order
    assert saturated > 50                     # the samples do drive the command into its limits
    if law.integral:
        assert np.any(law._z != 0.0)


def test_unbounded_command_and_coupled_model():
    # umax None (inf in cpar) and full (n, n) M, D: a matrix-vector product where numpy calls BLAS
    M = np.array([[3.0, 0.4, 0.0], [0.4, 2.0, 0.1], [0.0, 0.1, 1.5]])
    D = np.array([[1.0, 0.2, 0.0], [0.0, 0.5, 0.0], [0.1, 0.0, 0.7]])
    law = SlidingModeDesign(lam=[1.0, 2.0, 0.5], K=[3.0, 2.0, 1.0], phi=0.2, dt=0.01, M=M, D=D,
                            integral=True, measurement_rate=True).design(3).controller_
    assert np.all(np.isinf(law.kernel_parameters()[4 + 5 * 3:4 + 6 * 3]))
    worst, _ = _compare(law, seed=3)
    assert worst <= TOL
    diag = SlidingModeDesign(lam=2.0, K=3.0, phi=0.1, dt=0.01, M=[2.0, 1.0], D=0.5,
                             integral=True, measurement_rate=True).design(2).controller_
    assert _compare(diag, seed=4)[0] == 0.0


def test_reset_from_kernel_memory():
    law = _vehicle_law("default")
    assert np.all(law.kernel_memory() == 0.0)
    # resets mid-run: the Python law's reset and the compiled law on kernel_memory() agree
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
        smc_kernel_step(0.0, y[k], r[k], ydot[k], mem, cpar, out)
        assert np.array_equal(out, ref[k])


def test_uncovered_controllers_are_refused():
    law = SlidingModeDesign(lam=1.0, K=1.0, phi=0.1, dt=0.01, M=1.0).design(1).controller_
    with pytest.raises(NotImplementedError, match="measurement_rate"):
        law.kernel_parameters()
    law = SlidingModeDesign(lam=1.0, K=1.0, phi=0.1, dt=0.01, measurement_rate=True,
                            model=lambda t, y, yd, ar: ar).design(1).controller_
    with pytest.raises(NotImplementedError, match="model"):
        law.kernel_parameters()
