"""The sampled runtime of a continuous LTI controller (H-infinity, LQG/LTR, the MPC in LTI form)."""

from __future__ import annotations

import control
import numpy as np
from numba import njit

from rovlab._validate import positive
from rovlab.errors import InputError
from rovlab.linear.lti import as_plant, minimal_realization


@njit(cache=True)
def lti_kernel_step(t, y, r, ydot, mem, cpar, out):
    """Compiled `LTIController.step`, behind the scaling compensators of
    `rovlab.control.vehicle_channels.ScaledInner` when it has them: e = Post (r - y) (Post r -
    Post y), u = Pre (C x + D e), x <- A x + B e.

    cpar = [n_y, n_u, n_e, n_k (controller outputs), n_x, scaled | Post (n_e x n_y) | Pre (n_u x
    n_k) | A | B | C | D (row-major)], mem = [x (n_x) | scratch (n_x + n_e + n_k)].  The Python
    runtime multiplies with BLAS, so the two agree to round-off, not bit for bit.
    """
    ny, nu, ne, nk, nx = int(cpar[0]), int(cpar[1]), int(cpar[2]), int(cpar[3]), int(cpar[4])
    scaled = cpar[5] > 0.5
    o = 6
    post = cpar[o:o + ne * ny]
    o += ne * ny
    pre = cpar[o:o + nu * nk]
    o += nu * nk
    A = cpar[o:o + nx * nx]
    o += nx * nx
    B = cpar[o:o + nx * ne]
    o += nx * ne
    C = cpar[o:o + nk * nx]
    o += nk * nx
    D = cpar[o:o + nk * ne]
    x = mem[0:nx]
    xn = mem[nx:2 * nx]
    e = mem[2 * nx:2 * nx + ne]
    u = mem[2 * nx + ne:2 * nx + ne + nk]
    for i in range(ne):
        if scaled:
            ys = 0.0
            rs = 0.0
            for j in range(ny):
                ys += post[i * ny + j] * y[j]
                rs += post[i * ny + j] * r[j]
            e[i] = rs - ys
        else:
            e[i] = r[i] - y[i]
    for i in range(nk):
        acc = 0.0
        for j in range(nx):
            acc += C[i * nx + j] * x[j]
        for j in range(ne):
            acc += D[i * ne + j] * e[j]
        u[i] = acc
    for i in range(nx):
        acc = 0.0
        for j in range(nx):
            acc += A[i * nx + j] * x[j]
        for j in range(ne):
            acc += B[i * ne + j] * e[j]
        xn[i] = acc
    for i in range(nx):
        x[i] = xn[i]
    for i in range(nu):
        if scaled:
            acc = 0.0
            for j in range(nk):
                acc += pre[i * nk + j] * u[j]
            out[i] = acc
        else:
            out[i] = u[i]


def lti_kernel_parameters(law, pre=None, post=None) -> np.ndarray:
    """`lti_kernel_step`'s parameters of the `LTIController` ``law``, with the compensators
    ``pre`` (n_u x n_k) and ``post`` (n_e x n_y) when it runs on a scaled plant."""
    nk, ne = law.D_d_.shape
    nx = law.A_d_.shape[0]
    scaled = pre is not None
    post = np.eye(ne) if post is None else np.asarray(post, float)
    pre = np.eye(nk) if pre is None else np.asarray(pre, float)
    head = [post.shape[1], pre.shape[0], ne, nk, nx, float(scaled)]
    return np.concatenate([np.asarray(head, float), post.ravel(), pre.ravel(), law.A_d_.ravel(), law.B_d_.ravel(),
                           law.C_d_.ravel(), law.D_d_.ravel()]).astype(float)


def lti_kernel_memory(law) -> np.ndarray:
    nk, ne = law.D_d_.shape
    return np.zeros(2 * law.A_d_.shape[0] + ne + nk)


class LTIController:
    """Discrete-time runtime of a continuous LTI controller in error feedback, u = K (r - y).

    ``K`` is discretised at ``dt`` once, when the controller is built (the runtime object, not a
    design):

    * ``"zoh"`` (default): exact for an error held constant over each sample, which is what the
      sampled-data loop of `rovlab.sim` feeds it; fast controller poles (an H-infinity
      controller near gamma_opt has poles at 1e6-1e8 rad/s) map to z ~ 0, harmless.
    * ``"tustin"``: bilinear, preserves stability and maps the imaginary axis onto the unit
      circle (frequency warping near Nyquist); fast poles map to z ~ -1, an alternating mode
      that decays slowly, so reduce the controller first.

    Both through ``control.c2d`` (scipy ``cont2discrete``).  Each ``step`` computes
    ``e = r - y``, ``u = C_d x + D_d e`` and then ``x <- A_d x + B_d e``.

    Parameters
    ----------
    K : StateSpace
        Continuous controller, n_e inputs (errors) and n_u outputs.
    dt : float
        Sample time (s), > 0.
    method : {"zoh", "tustin"}
    name : str
    output_kind : str
        The protocol's command kind; the vehicle integration maps the channels to DOFs.

    Attributes
    ----------
    K_ : StateSpace
        The continuous controller.
    A_d_, B_d_, C_d_, D_d_ : ndarray
        The discretised realisation.
    x_ : ndarray
        The controller state (memory).
    n : int
        Number of channels (errors).
    """

    _METHODS = ("zoh", "tustin")

    def __init__(self, K, dt: float, method: str = "zoh", name: str = "lti",
                 output_kind: str = "tau_c"):
        if isinstance(K, control.TransferFunction):
            K = control.ss(K)
        if not isinstance(K, control.StateSpace) or not K.isctime():
            raise InputError("LTIController: K must be a continuous-time StateSpace or "
                             "TransferFunction")
        self.dt = positive("LTIController: dt", dt)
        if method not in self._METHODS:
            raise InputError(f"LTIController: method = {method!r}; choose one of "
                             f"{', '.join(self._METHODS)}")
        self.method = method
        self.name = name
        self.output_kind = output_kind
        self.K_ = K
        if K.nstates:
            Kd = control.c2d(K, self.dt, method=method)
            self.A_d_, self.B_d_, self.C_d_, self.D_d_ = (np.array(M, dtype=float)
                                                          for M in (Kd.A, Kd.B, Kd.C, Kd.D))
        else:
            self.A_d_ = np.zeros((0, 0))
            self.B_d_ = np.zeros((0, K.ninputs))
            self.C_d_ = np.zeros((K.noutputs, 0))
            self.D_d_ = np.array(K.D, dtype=float)
        if not np.all(np.isfinite(self.A_d_)):
            raise InputError(f"LTIController: the {method} discretisation at dt = {self.dt:g} s "
                             "is not finite (a controller pole at 2/dt for Tustin?)")
        self.n = K.ninputs
        self.input_names = tuple(K.input_labels)
        self.output_names = tuple(K.output_labels)
        self.x_ = np.zeros(self.A_d_.shape[0])

    def reset(self) -> None:
        """Zero the controller state."""
        self.x_ = np.zeros(self.A_d_.shape[0])

    def step(self, t: float, y, r=None) -> np.ndarray:
        """One sample: measurement ``y`` and reference ``r`` (default 0) -> command ``u``."""
        y = np.asarray(y, dtype=float).reshape(-1)
        e = -y if r is None else np.asarray(r, dtype=float).reshape(-1) - y
        if e.shape[0] != self.n:
            raise InputError(f"LTIController.step: expected {self.n} measurements and references, "
                             f"got {y.shape[0]}")
        u = self.C_d_ @ self.x_ + self.D_d_ @ e
        self.x_ = self.A_d_ @ self.x_ + self.B_d_ @ e
        return u

    def kernel_parameters(self) -> np.ndarray:
        """`lti_kernel_step`'s parameters (no scaling)."""
        return lti_kernel_parameters(self)

    def kernel_memory(self) -> np.ndarray:
        """`lti_kernel_step`'s memory at reset (the controller state zero)."""
        return lti_kernel_memory(self)

    def __repr__(self) -> str:
        return (f"LTIController(name={self.name!r}, order={self.A_d_.shape[0]}, n={self.n}, "
                f"dt={self.dt:g}, method={self.method!r})")


def design_plant(own: str, G, dt, discretization: str, minimal_plant: bool):
    """Shared preamble of the LTI designs: check dt and the discretisation, return the plant
    (its minimal realisation if asked: unobservable position integrators defeat synthesis)."""
    positive(f"{own}: dt", dt)
    if discretization not in LTIController._METHODS:
        raise InputError(f"{own}: discretization = {discretization!r}; choose one of "
                         f"{', '.join(LTIController._METHODS)}")
    G = as_plant(G, own)
    return minimal_realization(G) if minimal_plant else G
