"""Adapters from channel-level laws to the vehicle's Controller protocol (any controlled DOFs).

The vehicle controls the DOFs of its `rovlab.signals.Channels` (x, y, z, psi for the RRC ROV II;
all six for the BlueROV2 Heavy).  A channel law (PID, P-PI cascade, sliding mode, fuzzy PD, a
PD-outer cascade; `rovlab.control.pid` etc.) sees, per controlled DOF, the pose error carried
into the body frame and the body velocity as the measured rate:

    e_b = J(eta)^-1 (eta_ref - eta)  (heading error wrapped),   rate = nu - nu_ref

and is called as ``step(t, y=0, r=e_b, ydot=rate)``, so that ``r - y`` is the body-frame error and
a derivative on the measurement is minus the rate (the rate of e for a fixed set point; Fossen
2021 eq 12.54 in body coordinates).  Its commands are, as ``output_kind`` says, the generalised
forces of the controlled DOFs (``"tau_c"``: the others zero, allocated by the vehicle) or thrust
demands (``"thrust"``, one per thruster: the MPC and the H-infinity loop on a thrust plant).
"""

from __future__ import annotations

import numpy as np

from rovlab.errors import InputError
from rovlab.kinematics import body_pose_error
from rovlab.signals import Channels

_KINDS = ("tau_c", "thrust")


def _channels(channels) -> Channels:
    if isinstance(channels, Channels):
        return channels
    return Channels(tuple(channels))


def _check_kind(owner, kind):
    if kind not in _KINDS:
        raise InputError(f"{owner}: output_kind = {kind!r}; choose 'tau_c' or 'thrust'")


def to_command(u, channels: Channels, output_kind: str) -> np.ndarray:
    """Channel outputs as the vehicle's command: thrust demands as they are, or the 6-vector of
    generalised forces with the channels' entries set and the others zero."""
    u = np.asarray(u, float)
    if output_kind == "thrust":
        return u
    tau = np.zeros(6)
    tau[channels.index] = u
    return tau


def body_error(measurement, reference) -> np.ndarray:
    """J(eta)^-1 (eta_ref - eta) (6,) of a measurement and a reference [nu; eta]
    (`rovlab.kinematics.body_pose_error`)."""
    return body_pose_error(measurement[6:12], reference[6:12])


class BodyFrameChannels:
    """A channel law on the body-frame pose errors of ``channels`` (module docstring)."""

    def __init__(self, inner, channels, name: str | None = None, output_kind: str = "tau_c"):
        _check_kind("BodyFrameChannels", output_kind)
        self.output_kind = output_kind
        self.inner = inner
        self.channels = _channels(channels)
        self.name = name or getattr(inner, "name", type(inner).__name__)
        self._idx = self.channels.index

    @property
    def dofs(self) -> tuple:
        return self.channels.dofs

    def kernel(self):
        """(code, memory, parameters) of the compiled loop (`rovlab.control.kernels.channels_kernel`).

        Raises
        ------
        NotImplementedError
            The channel law has no compiled form (the simulator then calls `step`).
        """
        from rovlab.control.kernels import channels_kernel

        return channels_kernel(self)

    def reset(self) -> None:
        self.inner.reset()

    body_error = staticmethod(body_error)

    def step(self, t, measurement, reference) -> np.ndarray:
        y = np.asarray(measurement, float)
        eb = body_error(y, reference)[self._idx]
        rate = (y[0:6] - np.asarray(reference[0:6], float))[self._idx]
        u = self.inner.step(t, np.zeros(len(self._idx)), eb, rate)
        return to_command(u, self.channels, self.output_kind)


class VelocityChannels:
    """A velocity law on the channels: ``inner.step(t, nu[channels], nu_ref[channels])``.

    Paper 000 runs its MPC as a velocity controller (set points on the body velocities, no
    position loop); this adapter gives it the vehicle's Controller protocol.
    """

    def __init__(self, inner, channels, name: str | None = None, output_kind: str = "thrust", direct=None):
        _check_kind("VelocityChannels", output_kind)
        self.inner, self.output_kind = inner, output_kind
        self.channels = _channels(channels)
        # channels regulated by their pose (angle) instead of their velocity
        d = np.zeros(self.channels.n, bool) if direct is None else np.asarray(direct, bool)
        self._idx = np.where(d, 6 + self.channels.index, self.channels.index)
        self.name = name or getattr(inner, "name", type(inner).__name__)

    @property
    def dofs(self) -> tuple:
        return self.channels.dofs

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t, measurement, reference) -> np.ndarray:
        y = np.asarray(measurement, float)[self._idx]
        r = np.asarray(reference, float)[self._idx]
        return to_command(self.inner.step(t, y, r), self.channels, self.output_kind)


class ScaledInner:
    """An inner controller designed on the scaled plant Post G Pre, run in physical units.

    y_s = Post y, r_s = Post r, u = Pre K(r_s - y_s): the design-scaling compensators in the
    loop, as paper 001 Fig. 15-16 draw them (Post G Pre inside the inner loop).
    """

    def __init__(self, inner, pre, post, name: str | None = None):
        self.inner = inner
        self.post = np.asarray(post, float)
        self.pre = np.asarray(pre, float)
        self.name = name or getattr(inner, "name", "scaled")

    def reset(self) -> None:
        self.inner.reset()

    def step(self, t, y, r) -> np.ndarray:
        return self.pre @ np.asarray(self.inner.step(t, self.post @ np.asarray(y, float),
                                                      self.post @ np.asarray(r, float)), float)

    def kernel_parameters(self) -> np.ndarray:
        """The compiled LTI law with the compensators (`rovlab.control.lti_controller.lti_kernel_step`)."""
        from rovlab.control.lti_controller import LTIController, lti_kernel_parameters

        if not isinstance(self.inner, LTIController):
            raise NotImplementedError(f"ScaledInner: no compiled law for a {type(self.inner).__name__}")
        return lti_kernel_parameters(self.inner, self.pre, self.post)

    def kernel_memory(self) -> np.ndarray:
        from rovlab.control.lti_controller import lti_kernel_memory

        return lti_kernel_memory(self.inner)


def on_vehicle(law, plant, name: str, output_kind: str = "tau_c", reference_model=None, dt=None):
    """A position law designed on the vehicle plant ``plant``, run on its channels' body-frame
    errors (`BodyFrameChannels`), behind the reference model of the rule
    (`rovlab.control.tuning.reference_rule`) unless ``reference_model`` is False (a
    `ReferenceModel` object is used as given)."""
    return with_reference(BodyFrameChannels(law, plant.channels, name=name, output_kind=output_kind),
                          plant, reference_model, dt)


def with_reference(controller, plant, reference_model=None, dt=None):
    """``controller`` behind a reference model (see `on_vehicle`)."""
    from rovlab.control.reference_model import ReferenceFiltered, ReferenceModel

    if reference_model is False:
        return controller
    if isinstance(reference_model, ReferenceModel):
        return ReferenceFiltered(controller, reference_model)
    if reference_model not in (None, True):
        raise InputError(f"reference_model = {reference_model!r}: give True, False, None or a ReferenceModel")
    if dt is None:
        raise InputError("with_reference: the reference model needs the sample time dt")
    from rovlab.control.tuning import reference_rule

    return ReferenceFiltered(controller, reference_rule(plant, dt))
