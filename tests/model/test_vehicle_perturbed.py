"""Vehicle.perturbed: the parametric uncertainty of paper 001's Table 2 run."""

import numpy as np
import pytest

from rovlab.errors import InputError
from rovlab.model.coriolis import m2c
from rovlab.sim.tether import with_tether


def test_perturbed_scales_added_mass_and_damping_only(rov):
    p = with_tether(rov).perturbed(added_mass=1.2, damping=0.8)
    assert np.allclose(p.M_A, 1.2 * rov.M_A) and np.allclose(p.M_RB, rov.M_RB)
    assert np.allclose(p.params.M, rov.M_RB + 1.2 * rov.M_A)
    assert np.allclose(p.params.Minv @ p.params.M, np.eye(6))
    assert np.allclose(p.params.Dl, 0.8 * rov.params.Dl)
    assert p.tether_fit is not None and p.params.tether_on == 1
    nu = np.array([0.2, -0.1, 0.05, 0.0, 0.0, 0.1])
    C = m2c(p.params.M, nu)
    assert np.allclose(C + C.T, 0.0, atol=1e-12)  # still skew symmetric with the perturbed M


def test_the_model_runs_on_the_perturbed_matrices(rov):
    # at rest, level, with an external wrench only: nu_dot = M^-1 tau (no C, D or g terms)
    p = rov.perturbed(added_mass=1.5, damping=0.5)
    tau = np.array([10.0, -5.0, 3.0, 0.5, -0.2, 1.0])
    d = np.zeros(11)
    d[5:11] = tau
    for v in (rov, p):
        nu_dot = v.f(0.0, np.zeros(v.n_states), np.zeros(v.n_thrusters), d)[:6]
        assert np.allclose(nu_dot, np.linalg.solve(v.M_RB + v.M_A, tau), rtol=1e-10)
    # and damping acts scaled: at a surge speed the decelerations differ by the factor
    x = np.zeros(rov.n_states)
    x[0] = 0.3
    a0 = rov.f(0.0, x, np.zeros(4))[0] * rov.M[0, 0]
    a1 = p.f(0.0, x, np.zeros(4))[0] * p.M[0, 0]
    assert a1 == pytest.approx(0.5 * a0, rel=1e-6)


@pytest.mark.parametrize("kw", [{"added_mass": 0.0}, {"damping": -1.0}, {"damping": float("nan")}])
def test_perturbed_refuses_bad_factors(rov, kw):
    with pytest.raises(InputError, match="perturbed"):
        rov.perturbed(**kw)
