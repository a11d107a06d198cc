"""The vehicle model written a second time, in plain vectorised numpy.

It serves two purposes: it is the "plain-numpy RK4" peer of ``rovlab bench sim`` (what a user
would write without rovlab), and it is an independent recomputation that the tests hold the
compiled kernel to.  It deliberately shares no code with `rovlab.model.kernel`: matrices are
formed explicitly (C(nu) as a matrix, J(eta) from Fossen's closed forms) where the kernel works
element by element.
"""

from __future__ import annotations

import numpy as np


def _S(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _R(phi, theta, psi):
    cx, sx, cy, sy, cz, sz = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _T(phi, theta):
    return np.array([[1, np.sin(phi) * np.tan(theta), np.cos(phi) * np.tan(theta)],
                     [0, np.cos(phi), -np.sin(phi)],
                     [0, np.sin(phi) / np.cos(theta), np.cos(phi) / np.cos(theta)]])


def _C(M, nu):
    a1 = M[:3] @ nu
    a2 = M[3:] @ nu
    C = np.zeros((6, 6))
    C[:3, 3:] = C[3:, :3] = -_S(a1)
    C[3:, 3:] = -_S(a2)
    return C


def _g(W, B, rG, rB, phi, theta):
    # restoring forces as the body-frame weight and buoyancy acting at r_G and r_B
    R = _R(phi, theta, 0.0)
    fg = R.T @ np.array([0, 0, W])
    fb = R.T @ np.array([0, 0, -B])
    return -np.concatenate([fg + fb, np.cross(rG, fg) + np.cross(rB, fb)])


def numpy_rhs(x, cmd, d, p):
    """Same contract as `rovlab.model.kernel.vehicle_rhs`, returning xdot."""
    nu, eta, act = x[:6], x[6:12], x[12:]
    R = _R(*eta[3:6])
    vcb = R.T @ d[0:3]
    nur = nu - np.concatenate([vcb, np.zeros(3)])
    dnuc = np.concatenate([-np.cross(nu[3:6], vcb), np.zeros(3)])
    c = np.clip(cmd, p.f_min, p.f_max)
    tp = p.tp
    if p.model == 0:
        f, dact = c, np.zeros(0)
    elif p.model == 1:
        f, dact = act.copy(), (tp[:, 1] * c - act) / tp[:, 0]
    else:
        J_m, K_m, R_m, K_v, KTf, KTr, KQf, KQr, Vmax = tp[:, 2:11].T
        om_ss = np.where(c >= 0, np.sqrt(np.abs(c) / KTf), -np.sqrt(np.abs(c) / KTr))
        q_ss = np.where(c >= 0, KQf, KQr) * om_ss * np.abs(om_ss)
        V = np.clip(((K_v + K_m**2 / R_m) * om_ss + q_ss) * R_m / K_m, -Vmax, Vmax)
        f = np.where(act >= 0, KTf, KTr) * act * np.abs(act)
        q = np.where(act >= 0, KQf, KQr) * act * np.abs(act)
        dact = ((K_m / R_m) * V - (K_v + K_m**2 / R_m) * act - q) / J_m
    tau = p.T @ f + d[5:11]
    if p.tether_on:
        r = d[3:5] - eta[0:2]
        ex = np.array([abs(r[0]), r[0] ** 2, abs(r[0]) ** 3])
        ey = np.array([abs(r[1]), r[1] ** 2, abs(r[1]) ** 3])
        fx, fy = p.tDx @ ex, p.tDy @ ey
        fx[0] *= np.sign(r[0]) if r[0] != 0 else 1.0
        fy[1] *= np.sign(r[1]) if r[1] != 0 else 1.0
        fb = R.T @ (p.tC + fx + fy)
        tau = tau + np.concatenate([fb, np.cross(p.r_att, fb)])
    D = np.diag(p.Dl + p.Dq * np.abs(nur))
    nudot = dnuc + p.Minv @ (tau - _C(p.M, nur) @ nur - D @ nur - _g(p.W, p.B, p.r_G, p.r_B, eta[3], eta[4]))
    etadot = np.concatenate([R @ nu[:3], _T(eta[3], eta[4]) @ nu[3:]])
    return np.concatenate([nudot, etadot, dact])


def numpy_pd(y, ref, Kp, Kd):
    """The PD station-keeping law of `rovlab.control.pd`, in numpy."""
    J = np.zeros((6, 6))
    J[:3, :3] = _R(*y[9:12])
    J[3:, 3:] = _T(y[9], y[10])
    e = ref[6:12] - y[6:12]
    e[5] = (e[5] + np.pi) % (2 * np.pi) - np.pi
    return J.T @ (Kp * e) + Kd * (ref[:6] - y[:6])


def numpy_rk4_closed_loop(x0, p, T_pinv, Kp, Kd, ref, d, dt, n_steps):
    """Fixed-step RK4 with a ZOH PD at every step: the plain-numpy peer of the benchmark."""
    X = np.empty((n_steps + 1, x0.size))
    X[0] = x0
    x = x0.copy()
    for k in range(n_steps):
        cmd = T_pinv @ numpy_pd(x[:12], ref, Kp, Kd)
        k1 = numpy_rhs(x, cmd, d, p)
        k2 = numpy_rhs(x + 0.5 * dt * k1, cmd, d, p)
        k3 = numpy_rhs(x + 0.5 * dt * k2, cmd, d, p)
        k4 = numpy_rhs(x + dt * k3, cmd, d, p)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        X[k + 1] = x
    return X


# ------------------------------------------------------------------------ a batch, vectorised
def _rot_batch(phi, theta, psi):
    """R_b^n of every vehicle (B, 3, 3), from Fossen's closed form (eq 2.18)."""
    cx, sx, cy, sy, cz, sz = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    R = np.empty(phi.shape + (3, 3))
    R[:, 0, 0] = cz * cy
    R[:, 0, 1] = -sz * cx + cz * sy * sx
    R[:, 0, 2] = sz * sx + cz * cx * sy
    R[:, 1, 0] = sz * cy
    R[:, 1, 1] = cz * cx + sx * sy * sz
    R[:, 1, 2] = -cz * sx + sy * sz * cx
    R[:, 2, 0] = -sy
    R[:, 2, 1] = cy * sx
    R[:, 2, 2] = cy * cx
    return R


def numpy_rhs_batch(X, CMD, D, P):
    """`numpy_rhs` for B vehicles at once, vectorised over the first axis (what a numpy user
    writes for a batch): X (B, nx), CMD (B, n), D (B, 11); P a dict of the vehicles' parameters
    stacked on a first axis (M, Minv (B, 6, 6), T (B, 6, n), Dl, Dq (B, 6), W, B (B,), r_G, r_B,
    r_att (B, 3), f_min, f_max, tau_T, k (B, n), tC (B, 3), tDx, tDy (B, 3, 3), tether (B,) bool).
    First-order thrusters."""
    nu, eta, act = X[:, :6], X[:, 6:12], X[:, 12:]
    R = _rot_batch(eta[:, 3], eta[:, 4], eta[:, 5])
    vcb = np.einsum("bji,bj->bi", R, D[:, 0:3])
    nur = nu.copy()
    nur[:, :3] -= vcb
    dnuc = np.zeros_like(nu)
    dnuc[:, :3] = -np.cross(nu[:, 3:6], vcb)
    c = np.clip(CMD, P["f_min"], P["f_max"])
    f, dact = act, (P["k"] * c - act) / P["tau_T"]
    tau = np.einsum("bij,bj->bi", P["T"], f) + D[:, 5:11]
    r = D[:, 3:5] - eta[:, 0:2]
    a = np.abs(r)
    ex = np.stack([a[:, 0], a[:, 0] ** 2, a[:, 0] ** 3], 1)
    ey = np.stack([a[:, 1], a[:, 1] ** 2, a[:, 1] ** 3], 1)
    fx = np.einsum("bij,bj->bi", P["tDx"], ex)
    fy = np.einsum("bij,bj->bi", P["tDy"], ey)
    fx[:, 0] *= np.where(r[:, 0] < 0, -1.0, 1.0)
    fy[:, 1] *= np.where(r[:, 1] < 0, -1.0, 1.0)
    fb = np.einsum("bji,bj->bi", R, P["tC"] + fx + fy) * P["tether"][:, None]
    tau[:, :3] += fb
    tau[:, 3:] += np.cross(P["r_att"], fb)
    a1 = np.einsum("bij,bj->bi", P["M"][:, :3], nur)
    a2 = np.einsum("bij,bj->bi", P["M"][:, 3:], nur)
    cv = np.concatenate([np.cross(nur[:, 3:], a1), np.cross(nur[:, :3], a1) + np.cross(nur[:, 3:], a2)], 1)
    Rg = _rot_batch(eta[:, 3], eta[:, 4], np.zeros_like(eta[:, 3]))
    fg = Rg[:, 2, :] * P["W"][:, None]
    fbu = -Rg[:, 2, :] * P["B"][:, None]
    g = -np.concatenate([fg + fbu, np.cross(P["r_G"], fg) + np.cross(P["r_B"], fbu)], 1)
    rhs = tau - cv - (P["Dl"] + P["Dq"] * np.abs(nur)) * nur - g
    nudot = dnuc + np.einsum("bij,bj->bi", P["Minv"], rhs)
    ph, th = eta[:, 3], eta[:, 4]
    w = nu[:, 3:]
    ang = np.stack([w[:, 0] + np.sin(ph) * np.tan(th) * w[:, 1] + np.cos(ph) * np.tan(th) * w[:, 2],
                    np.cos(ph) * w[:, 1] - np.sin(ph) * w[:, 2],
                    (np.sin(ph) * w[:, 1] + np.cos(ph) * w[:, 2]) / np.cos(th)], 1)
    return np.concatenate([nudot, np.einsum("bij,bj->bi", R, nu[:, :3]), ang, dact], 1)


def numpy_pd_batch(Y, REF, Kp, Kd):
    """`numpy_pd` for B vehicles (Y, REF (B, 12), Kp, Kd (B, 6))."""
    R = _rot_batch(Y[:, 9], Y[:, 10], Y[:, 11])
    ph, th = Y[:, 9], Y[:, 10]
    e = REF[:, 6:12] - Y[:, 6:12]
    e[:, 5] = (e[:, 5] + np.pi) % (2 * np.pi) - np.pi
    ke = Kp * e
    out = Kd * (REF[:, :6] - Y[:, :6])
    out[:, :3] += np.einsum("bji,bj->bi", R, ke[:, :3])
    # T_Theta^T (K_p e)_Theta
    k3, k4, k5 = ke[:, 3], ke[:, 4], ke[:, 5]
    out[:, 3] += k3
    out[:, 4] += np.sin(ph) * np.tan(th) * k3 + np.cos(ph) * k4 + np.sin(ph) / np.cos(th) * k5
    out[:, 5] += np.cos(ph) * np.tan(th) * k3 - np.sin(ph) * k4 + np.cos(ph) / np.cos(th) * k5
    return out


def numpy_rk4_batch(X0, P, T_pinv, Kp, Kd, REF, D, dt, n_steps, record_every=1):
    """Fixed-step RK4 of B vehicles with a ZOH PD at every step, vectorised over the vehicles:
    the numpy peer of ``rovlab bench batch``.  Returns the states at every ``record_every``-th step
    (n_rec, B, nx)."""
    x = X0.copy()
    out = [x.copy()]
    for k in range(n_steps):
        cmd = np.einsum("bij,bj->bi", T_pinv, numpy_pd_batch(x[:, :12], REF, Kp, Kd))
        k1 = numpy_rhs_batch(x, cmd, D, P)
        k2 = numpy_rhs_batch(x + 0.5 * dt * k1, cmd, D, P)
        k3 = numpy_rhs_batch(x + 0.5 * dt * k2, cmd, D, P)
        k4 = numpy_rhs_batch(x + dt * k3, cmd, D, P)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (k + 1) % record_every == 0:
            out.append(x.copy())
    return np.stack(out)
