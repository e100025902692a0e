"""Robot: a composition's URDF loaded into Pinocchio, with the quantities the stages need.

All positions and wrenches are expressed in the robot's base frame (the base module's ``in``
frame, the URDF root); :class:`~synth.model.task.Task` converts world-frame task data into it.
Joint positions ``q`` are in [rad] for revolute and [m] for prismatic joints, base to tip.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from synth.exceptions import ModelError
from synth.model.assembly import TCP_LINK, assemble_urdf, module_prefix
from synth.model.composition import Composition
from synth.model.module import ModuleSpec


@dataclass(frozen=True)
class BodyShape:
    """The collision cylinder of one module, attached to a Pinocchio frame.

    Attributes:
        module: Position of the module in the composition (0 = base).
        kind: The module's kind (the collision model adds a sphere at the TCP for the end
            effector, Sec. III-C).
        frame_id: Pinocchio frame of the link that carries the cylinder.
        T_frame_cylinder: 4x4 pose of the cylinder (axis z, centred) in that frame.
        radius: [m].
        length: [m].
    """

    module: int
    kind: str
    frame_id: int
    T_frame_cylinder: np.ndarray
    radius: float
    length: float


@dataclass(frozen=True, eq=False)
class _PayloadModel:
    """A copy of a robot's model whose only mass is a 1 kg point at the TCP, its gravity the
    force on the TCP [N/kg] (``model``, ``data``, and a pool for ``rneaInParallel``, built
    when first used)."""

    model: pin.Model
    data: pin.Data

    @property
    def pair(self) -> tuple[pin.Model, pin.Data]:
        """(model, data), the arguments of its Pinocchio calls."""
        return self.model, self.data

    @cached_property
    def pool(self) -> pin.ModelPool:
        return pin.ModelPool(self.model, 1)

    @classmethod
    def of(cls, model: pin.Model, tcp_frame: int, force: np.ndarray) -> _PayloadModel:
        payload = pin.Model(model)
        for j in range(len(payload.inertias)):
            payload.inertias[j] = pin.Inertia.Zero()
        frame = payload.frames[tcp_frame]
        point = pin.Inertia(1.0, frame.placement.translation, np.zeros((3, 3)))
        payload.appendBodyToJoint(frame.parentJoint, point, pin.SE3.Identity())
        payload.gravity.linear = np.asarray(force, dtype=float)
        return cls(payload, payload.createData())


@functools.cache
def _devnull() -> int:
    """A descriptor of the null device, opened once per process (kept open)."""
    return os.open(os.devnull, os.O_WRONLY)


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence urdfdom's stderr chatter while Pinocchio parses (errors still raise)."""
    try:
        fd = os.dup(2)
    except OSError:  # pragma: no cover - no stderr
        yield
        return
    try:
        os.dup2(_devnull(), 2)
        yield
    finally:
        os.dup2(fd, 2)
        os.close(fd)


def _build_model(urdf: str, composition: Composition | None) -> pin.Model:
    """Pinocchio's model of a URDF text (a ModelError naming the composition if it fails)."""
    try:
        with _quiet_stderr():
            return pin.buildModelFromXML(urdf)
    except (ValueError, RuntimeError) as e:
        name = composition.name if composition else "the URDF"
        raise ModelError(f"{name}: Pinocchio cannot build a model: {e}") from e


class KinematicModel:
    """A composition's joints, frames and limits in Pinocchio, without its masses: the model
    of its URDF without inertial, visual and collision elements. Its frames, joint placements
    and limits are those of :class:`Robot`'s model, so its forward kinematics is the same bit
    for bit; it builds in about half the time. What checks IK solutions on the URDF
    (:func:`synth.physics.ik.verify_many`) reads.

    Attributes:
        model, data: The ``pin.Model`` and a ``pin.Data`` of its own.
        nq: The DOF.
        lower, upper: Joint limits [rad | m], shape (nq,).
        tcp_frame: Pinocchio frame id of the TCP.
    """

    def __init__(self, composition: Composition):
        urdf = assemble_urdf(composition, shapes=False, inertial=False)
        self.model = model = _build_model(urdf, composition)
        self.data = model.createData()
        self.nq = model.nq
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        self.tcp_frame = model.getFrameId(TCP_LINK)


class Robot:
    """Pinocchio model of one composition (FK, Jacobian, static torques, collision bodies).

    Attributes:
        composition: The composition, when built from one.
        urdf: The URDF text of the robot (for a composition, with its visual and collision
            elements; the model is built from the same text without them).
        model: The ``pin.Model``.
        data: A ``pin.Data`` owned by this robot (not thread-safe).
        nq: Number of joint positions (the DOF).
        lower: Lower joint limits [rad | m], shape (nq,).
        upper: Upper joint limits [rad | m], shape (nq,).
        effort: Torque/force limits tau_max [N m | N], shape (nq,).
        prismatic: True where a joint is prismatic, shape (nq,).
        tcp_frame: Pinocchio frame id of the TCP.
        bodies: The collision cylinders, base to end effector.
        masses: False when the model was built without the URDF's inertial elements (its
            bodies have no mass: only for what reads none, see :meth:`from_composition`).
    """

    def __init__(
        self,
        urdf: str,
        composition: Composition | None = None,
        *,
        shapes: bool = True,
        masses: bool = True,
    ):
        """``shapes``: False when ``urdf`` is the composition's without visual and collision
        elements (quicker to parse, the same model); :attr:`urdf` then assembles the whole
        one when first read. ``masses``: False when it has no inertial elements either."""
        self.composition = composition
        self.masses = masses
        self._urdf = urdf if shapes or composition is None else None
        self.model = model = _build_model(urdf, composition)
        self.data = model.createData()
        self.nq = model.nq
        if model.nq != model.nv:
            raise ModelError("synth supports revolute and prismatic joints only (nq == nv)")
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        self.effort = model.effortLimit.copy()
        self.prismatic = np.array(
            [
                model.joints[j].shortname().startswith("JointModelP")
                for j in range(1, model.njoints)
            ],
            dtype=bool,
        )
        if not model.existFrame(TCP_LINK):
            raise ModelError(f"the URDF has no '{TCP_LINK}' link")
        self.tcp_frame = model.getFrameId(TCP_LINK)
        self.cache: dict[object, object] = {}
        """Objects derived from this robot and a task (certifiers, collision models)."""

    @classmethod
    def from_composition(cls, composition: Composition, *, masses: bool = True) -> Robot:
        """Build the composition's model (from its URDF without the visual and collision
        elements, which the model does not read: 0.6 of the time).

        ``masses=False``: without the inertial elements too (0.7 of the time again at 7 DOF):
        the same joints, frames, limits and effort limits, so the same FK, Jacobians and
        torques of wrenches at the TCP (:meth:`static_torques` without ``gravity``, whose
        payload model zeroes the inertias anyway) bit for bit; the modules' weight and the
        dynamics would be zero, so only for what reads neither."""
        urdf = assemble_urdf(composition, shapes=False, inertial=masses)
        return cls(urdf, composition, shapes=False, masses=masses)

    @property
    def urdf(self) -> str:
        """The URDF text of the robot (for a composition, the whole one)."""
        if self._urdf is None:
            assert self.composition is not None
            self._urdf = assemble_urdf(self.composition)
        return self._urdf

    @cached_property
    def bodies(self) -> tuple[BodyShape, ...]:
        """The collision cylinders, base to end effector (found when first read: the
        kinematics and static stages do not)."""
        if self.composition is None:
            return ()
        bodies = []
        for position, spec in enumerate(self.composition.modules):
            for cylinder in spec.collisions:
                name = module_prefix(position, spec) + cylinder.link
                frame = self.model.getFrameId(name, pin.FrameType.BODY)
                bodies.append(
                    BodyShape(
                        position,
                        spec.kind,
                        frame,
                        cylinder.T_link_cylinder,
                        cylinder.radius,
                        cylinder.length,
                    )
                )
        return tuple(bodies)

    # ------------------------------------------------------------------ kinematics

    def _q(self, q: npt.ArrayLike) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ValueError(f"q must have shape ({self.nq},), got {q.shape}")
        return q

    def tcp_pose(self, q: npt.ArrayLike) -> np.ndarray:
        """T_base_tcp: 4x4 pose of the TCP in the base frame."""
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return self.data.oMf[self.tcp_frame].homogeneous.copy()

    def tcp_position(self, q: npt.ArrayLike) -> np.ndarray:
        """p_base_tcp [m], shape (3,)."""
        pin.forwardKinematics(self.model, self.data, self._q(q))
        return pin.updateFramePlacement(self.model, self.data, self.tcp_frame).translation.copy()

    def jacobian(self, q: npt.ArrayLike) -> np.ndarray:
        """TCP Jacobian (6, nq), rows (linear [m/unit q], angular [rad/unit q]) in base axes.

        Pinocchio's ``LOCAL_WORLD_ALIGNED``: the velocity of the TCP point, axes of the base.
        """
        return pin.computeFrameJacobian(
            self.model, self.data, self._q(q), self.tcp_frame, pin.LOCAL_WORLD_ALIGNED
        ).copy()

    def static_torques(
        self,
        q: npt.ArrayLike,
        force: npt.ArrayLike,
        moment: npt.ArrayLike = (0.0, 0.0, 0.0),
        *,
        gravity: npt.ArrayLike | None = None,
    ) -> np.ndarray:
        """Joint torques/forces that hold a wrench at the TCP, eqs. (4-5) [N m | N].

        ``tau = g(q) - J(q)^T F`` with ``F = (force [N], moment [N m])``, the wrench the payload
        exerts on the TCP in base axes. ``g(q)`` is the gravity of the module masses under
        ``gravity`` [m/s^2, base frame], or zero when ``gravity`` is None (the paper's test).
        Only magnitudes are compared with limits, so the sign convention is that of holding.
        A force alone (no moment, no gravity) takes one Pinocchio call
        (:meth:`force_torques`); otherwise the arithmetic is :meth:`static_torques_many`'s
        (one formula, so the two agree bit for bit on every CPU).
        """
        q = self._q(q)
        f, n = np.asarray(force, dtype=float), np.asarray(moment, dtype=float)
        if gravity is None and not n.any():
            return self.force_torques(q, f)
        return self.static_torques_many(q[None], f, n, gravity=gravity)[0]

    def static_torques_many(
        self,
        Q: npt.ArrayLike,
        force: npt.ArrayLike,
        moment: npt.ArrayLike = (0.0, 0.0, 0.0),
        *,
        gravity: npt.ArrayLike | None = None,
    ) -> np.ndarray:
        """:meth:`static_torques` at each configuration of Q (m, nq), shape (m, nq) [N m | N].

        The same formula, in one loop with the wrench converted once, or for a force alone in
        one Pinocchio call over all configurations (``rneaInParallel`` on :meth:`_payload`'s
        model); the values are equal to :meth:`static_torques`'s, bit for bit.
        """
        Q = np.asarray(Q, dtype=float).reshape(-1, self.nq)
        f, n = np.asarray(force, dtype=float), np.asarray(moment, dtype=float)
        if gravity is None and not n.any():
            payload = self._payload(f)
            if len(Q) <= 16:  # a few: not worth a pool
                gravity_of = pin.computeGeneralizedGravity
                return np.array([gravity_of(payload.model, payload.data, q) for q in Q]).reshape(
                    -1, self.nq
                )
            tau = np.empty((len(Q), self.nq))
            zero = np.zeros((self.nq, len(Q)), order="F")
            pin.rneaInParallel(1, payload.pool, Q.T, zero, zero, tau.T)  # g(q), column by column
            return tau
        model, data, tcp, frame = self.model, self.data, self.tcp_frame, pin.LOCAL_WORLD_ALIGNED
        jacobian = pin.computeFrameJacobian
        J = np.array([jacobian(model, data, q, tcp, frame) for q in Q]).reshape(-1, 6, self.nq)
        tau = -(np.einsum("kij,i->kj", J[:, :3], f) + np.einsum("kij,i->kj", J[:, 3:], n))
        if gravity is not None:
            self._need_masses()
            model.gravity.linear = np.asarray(gravity, dtype=float)
            for k, q in enumerate(Q):
                tau[k] = tau[k] + pin.computeGeneralizedGravity(model, data, q)
        return tau

    def _need_masses(self) -> None:
        if not self.masses:
            raise ModelError("the modules' weight needs a robot built with its masses")

    def force_torques(self, q: npt.ArrayLike, force: np.ndarray) -> np.ndarray:
        """:meth:`static_torques` of a force alone, ``-J(q)^T force`` [N m | N], in one
        Pinocchio call (the generalised gravity of :meth:`_payload`'s model)."""
        payload = self._payload(force)
        return pin.computeGeneralizedGravity(payload.model, payload.data, self._q(q))

    def force_torques_of(self, force: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """:meth:`force_torques` of one force as a function of q (nq,) float64 alone (the
        same Pinocchio call, bit for bit, without the lookups and checks: for many calls)."""
        return functools.partial(pin.computeGeneralizedGravity, *self._payload(force).pair)

    def _payload(self, force: np.ndarray) -> _PayloadModel:
        """The model with 1 kg at the TCP as its only mass, under a uniform field ``force``
        [N/kg] (kept in :attr:`cache`): its generalised gravity is ``g(q) = -J(q)^T force``, the
        torques that hold the force at the TCP, one Pinocchio call a configuration."""
        key = ("payload model", force.tobytes())
        payload = self.cache.get(key)
        if payload is None:
            payload = self.cache[key] = _PayloadModel.of(self.model, self.tcp_frame, force)
        assert isinstance(payload, _PayloadModel)
        return payload

    def levers(self, q: npt.ArrayLike) -> np.ndarray:
        """|p_tcp - o_i| [m]: the distance from each joint's origin to the TCP, shape (nq,)."""
        pin.forwardKinematics(self.model, self.data, self._q(q))
        p = pin.updateFramePlacement(self.model, self.data, self.tcp_frame).translation
        origins = np.array([self.data.oMi[j].translation for j in range(1, self.model.njoints)])
        return np.sqrt(((origins - p) ** 2).sum(axis=1))

    def within_limits(self, q: npt.ArrayLike, tol: float = 1e-9) -> bool:
        """True when lower - tol <= q <= upper + tol."""
        q = self._q(q)
        return bool((q >= self.lower - tol).all() and (q <= self.upper + tol).all())

    def cylinder_poses(self, q: npt.ArrayLike) -> np.ndarray:
        """Poses of the modules' collision cylinders in the base frame, shape (n_modules, 4, 4)."""
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return np.array(
            [self.data.oMf[b.frame_id].homogeneous @ b.T_frame_cylinder for b in self.bodies]
        )

    def segments(self, q: npt.ArrayLike) -> np.ndarray:
        """End points of each module's cylinder axis in the base frame [m], shape (n, 2, 3)."""
        poses = self.cylinder_poses(q)
        half = np.array([b.length / 2 for b in self.bodies])[:, None]
        centre, axis = poses[:, :3, 3], poses[:, :3, 2]
        return np.stack([centre - half * axis, centre + half * axis], axis=1)

    def joint_positions(self, q: npt.ArrayLike) -> np.ndarray:
        """Mid-points of the joint modules (their cylinder centres) [m], shape (n_joints, 3)."""
        poses = self.cylinder_poses(q)
        return np.array([poses[i, :3, 3] for i, b in enumerate(self.bodies) if b.kind == "joint"])

    def link_segments(self, q: npt.ArrayLike) -> np.ndarray:
        """End points of the link modules' segments [m], shape (n_links, 2, 3)."""
        segments = self.segments(q)
        return segments[[i for i, b in enumerate(self.bodies) if b.kind == "link"]]

    @cached_property
    def lever_bounds(self) -> np.ndarray:
        """L_i [m]: the chain beyond joint i lies within L_i of the joint's origin, shape (nq,).

        The sum of the module lengths from joint i's module to the end effector (prismatic
        joints at their maximum).
        """
        modules = self._modules()
        return np.array(
            [
                sum(m.length for m in modules[k:])
                for k, m in enumerate(modules)
                for _ in m.joints  # a module's joints share its bound
            ]
        )

    @cached_property
    def mass_beyond(self) -> np.ndarray:
        """M_i [kg]: the mass of the modules from joint i's module to the end, shape (nq,)."""
        modules = self._modules()
        return np.array(
            [sum(m.mass for m in modules[k:]) for k, m in enumerate(modules) for _ in m.joints]
        )

    def _modules(self) -> tuple[ModuleSpec, ...]:
        if self.composition is None:
            raise ModelError("this needs the composition the robot was built from")
        return self.composition.modules

    @property
    def reach_length(self) -> float:
        """Eq. (3) for the composition, prismatic joints at their maximum [m]."""
        if self.composition is None:
            raise ModelError("reach_length needs the composition the robot was built from")
        return self.composition.reach_length
