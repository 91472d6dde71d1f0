"""The robot in MuJoCo: the project's own URDF as an ``mujoco.MjModel``, and the state maps.

MuJoCo is an optional peer of the Pinocchio simulator (``pip install mujoco``; it is in the dev
extra): the tests use it as an oracle of the dynamics and the standing statics, the benchmark as
the speed reference, and users can take the robot there. The recipe (measured with MuJoCo 4.1):

* ``MjSpec.from_file(urdf)`` with ``compiler.fusestatic = False`` (else the root ``chassis`` is
  fused into the world) and a free joint added on ``chassis``: ``nq = 49, nv = 48``, the
  masses, inertias and limits of the URDF;
* optionally a ground plane at ``z = 0`` (``floor``) and a position servo per joint with the
  gains of :class:`~athlete_opt.sim.servos.ServoGains` and the URDF effort limits
  (``servos``; actuator ``k`` drives the joint of ``v[6 + k]``, so ``data.ctrl`` takes the
  simulator's ``q_ref`` as it is);
* only the wheels and the chassis collide (with the floor): the leg links are visual in the
  project's contact model too.

Conventions (:func:`to_mujoco_state`, :func:`velocity_map`): MuJoCo's free-joint quaternion is
``w x y z`` (Pinocchio's ``x y z w``) and its free-joint linear velocity is in the *world* frame
(Pinocchio's in the base frame; both angular velocities are in the base frame). With ``R`` the
chassis rotation and ``P`` the joint permutation, ``v_mj = T v_pin`` with
``T = blkdiag(R, I_3, P)``; generalized forces map as ``tau_mj = T tau_pin`` (``T`` is
orthogonal) and accelerations as ``a_mj = T a_pin + [R (w x v_lin); 0; 0]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput
from athlete_opt.robot import AthleteModel
from athlete_opt.sim.bounds import is_number
from athlete_opt.sim.servos import ServoGains, Servos

if TYPE_CHECKING:
    import mujoco

__all__ = ["JointMap", "joint_map", "mujoco_model", "to_mujoco_state", "velocity_map"]


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - the dev extra installs it
        raise ImportError(
            f"athlete_opt.sim.mujoco_model needs MuJoCo (pip install mujoco): {exc}"
        ) from exc
    return mujoco


def mujoco_model(
    robot: AthleteModel,
    floor: bool = True,
    *,
    servos: bool = True,
    dt: float = 1e-3,
    gains: ServoGains | None = None,
    friction: float = 1.0,
) -> mujoco.MjModel:
    """The robot as a MuJoCo model, from the robot's URDF.

    Args:
        robot: the robot (its ``urdf_path`` is loaded).
        floor: add a ground plane at ``z = 0`` that the wheels and the chassis touch.
        servos: add a position servo per joint (``kp``, ``kd`` of ``gains``, force limited to
            the URDF effort limits), actuator ``k`` on the joint of ``v[6 + k]``.
        dt: the model's time step [s].
        gains: the servo gains (default ``ServoGains()``, the simulator's).
        friction: sliding friction coefficient of the floor [-].

    Returns:
        The compiled ``mujoco.MjModel`` (implicit-in-velocity integrator, ``implicitfast``, so
        the servo damping is stable at the simulator's step).

    Raises:
        InvalidInput: a bad argument.
        ImportError: MuJoCo is not installed.
    """
    if not isinstance(robot, AthleteModel):
        raise InvalidInput(f"robot must be an AthleteModel, got {type(robot).__name__}")
    if not is_number(dt) or not 0.0 < dt <= 0.01:
        raise InvalidInput(f"dt must be in (0, 0.01] s, got {dt!r}")
    if not is_number(friction) or not 0.0 < friction <= 10.0:
        raise InvalidInput(f"friction must be in (0, 10], got {friction!r}")
    mj = _mujoco()
    spec = mj.MjSpec.from_file(str(robot.urdf_path))
    spec.compiler.fusestatic = False
    spec.body("chassis").add_freejoint()
    spec.option.timestep = float(dt)
    spec.option.integrator = mj.mjtIntegrator.mjINT_IMPLICITFAST
    for g in spec.geoms:
        body = g.parent.name
        touches = body == "chassis" or body.endswith("_wheel_link")
        g.contype, g.conaffinity = (1, 0) if touches else (0, 0)
    if floor:
        spec.worldbody.add_geom(
            name="floor",
            type=mj.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 1.0],
            contype=0,
            conaffinity=1,
            friction=[float(friction), 0.005, 0.0001],
        )
    if servos:
        srv = Servos(robot, gains if gains is not None else ServoGains(), float(dt))
        for k in range(robot.model.nv - 6):
            name = robot.model.names[k + 2]
            act = spec.add_actuator(name=f"{name}_servo", target=name)
            act.trntype = mj.mjtTrn.mjTRN_JOINT
            act.set_to_position(kp=float(srv.kp[k]), kv=float(srv.kd[k]))
            act.forcelimited = True
            act.forcerange = [-float(srv.limit[k]), float(srv.limit[k])]
    return spec.compile()


@dataclass(frozen=True)
class JointMap:
    """Where each Pinocchio joint coordinate lives in a MuJoCo model of the robot.

    Attributes:
        qpos: ``(42,)`` index in ``qpos`` of the joint of ``q[7 + k]``.
        dof: ``(42,)`` index in ``qvel`` of the joint of ``v[6 + k]``.
    """

    qpos: np.ndarray
    dof: np.ndarray


def joint_map(robot: AthleteModel, model: mujoco.MjModel) -> JointMap:
    """The joint permutation between ``robot`` (Pinocchio order) and ``model`` (by name).

    Raises:
        InvalidInput: ``model`` lacks one of the robot's joints or a free joint first.
    """
    mj = _mujoco()
    if model.njnt < 1 or model.jnt_type[0] != mj.mjtJoint.mjJNT_FREE:
        raise InvalidInput("the MuJoCo model's first joint must be the chassis free joint")
    qpos, dof = [], []
    for k in range(robot.model.nv - 6):
        name = robot.model.names[k + 2]
        j = mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise InvalidInput(f"the MuJoCo model has no joint {name!r}")
        qpos.append(int(model.jnt_qposadr[j]))
        dof.append(int(model.jnt_dofadr[j]))
    return JointMap(np.array(qpos), np.array(dof))


def velocity_map(jmap: JointMap, q: np.ndarray) -> np.ndarray:
    """``T`` ``(48, 48)`` with ``v_mj = T v_pin`` at Pinocchio configuration ``q``.

    The rows are MuJoCo's ``qvel`` order, the columns Pinocchio's ``v`` order.
    """
    nv = 6 + jmap.dof.size
    t = np.zeros((nv, nv))
    t[:3, :3] = pin.Quaternion(np.asarray(q[3:7], dtype=float)).matrix()
    t[3:6, 3:6] = np.eye(3)
    t[jmap.dof, np.arange(6, nv)] = 1.0
    return t


def to_mujoco_state(
    jmap: JointMap, q: np.ndarray, v: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos, qvel)`` of MuJoCo for Pinocchio's ``(q, v)`` (``v`` default zero)."""
    q = np.asarray(q, dtype=float)
    qpos = np.zeros(q.size)
    qpos[:3] = q[:3]
    qpos[3] = q[6]
    qpos[4:7] = q[3:6]
    qpos[jmap.qpos] = q[7:]
    nv = 6 + jmap.dof.size
    vv = np.zeros(nv) if v is None else np.asarray(v, dtype=float)
    return qpos, velocity_map(jmap, q) @ vv
