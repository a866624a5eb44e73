"""A fabgen MJCF file in MuJoCo: static equilibrium under a tendon force, and what to compare.

Needs ``mujoco`` (``pip install mujoco``), imported when a function here runs;
fabgen's build never calls these (the tests and ``examples/`` do).

- :func:`equilibrium`: the pose where the forces balance at rest,
  ``qfrc_smooth + qfrc_constraint = 0``: ``qfrc_passive + qfrc_actuator``
  (the springs and the tendon motor), less ``qfrc_bias`` (gravity, when it is
  on), plus the constraint forces (the couplings that make a flexure's hinges
  turn together, and contacts). Newton's method on MuJoCo's own forces with a
  central-difference Jacobian and a backtracking step; it reports the contacts
  at the pose found (fabgen's statics have none).
- :func:`settle`: the same found dynamically, ``mj_step`` until every joint
  speed is below a bound (checks that the damping and armature let it settle).
- :func:`finger_state`: per flexure the summed hinge angle (fabgen's joint
  angle), the fingertip in the finger's base frame (mm) and the tendon length (mm).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

_HINGE = re.compile(r"^(?P<finger>.+)/flexure-(?P<joint>\d+)/hinge-(?P<hinge>\d+)$")


@dataclass(frozen=True, eq=False)
class Equilibrium:
    qpos: np.ndarray
    residual: float  # max |generalised force| left, N·m
    iterations: int
    contacts: int


def load(path):
    """``(model, data)`` of an MJCF file."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(path))
    return model, mujoco.MjData(model)


def _forces(model, data, qpos: np.ndarray) -> np.ndarray:
    """The generalised force left at ``qpos`` at rest, ``M qacc`` (N·m)."""
    import mujoco

    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    return data.qfrc_smooth + data.qfrc_constraint


def set_pull(model, data, finger: str, force_n: float) -> None:
    """The tendon force of ``finger``'s motor (``<finger>/pull``), N."""
    data.actuator(f"{finger}/pull").ctrl[0] = force_n


def equilibrium(model, data, qpos0=None, tolerance: float = 1e-12, max_iter: int = 50,
                step: float = 1e-7) -> Equilibrium:
    """Newton's method on ``qfrc_smooth + qfrc_constraint`` from ``qpos0`` (default: rest).

    Every joint is a hinge (``nq == nv``). A step that does not reduce the
    residual is halved (up to 30 times). Stops when the largest step is below
    ``tolerance`` rad; leaves ``data`` at the pose found.
    """
    q = np.array(model.qpos0 if qpos0 is None else qpos0, dtype=float)
    eye = np.eye(model.nv) * step
    r = _forces(model, data, q)
    for iteration in range(1, max_iter + 1):
        jac = np.empty((model.nv, model.nv))
        for i in range(model.nv):
            jac[:, i] = (_forces(model, data, q + eye[i]) - _forces(model, data, q - eye[i])) / (2 * step)
        delta = np.linalg.lstsq(jac, -r, rcond=None)[0]
        for _ in range(30):
            trial = _forces(model, data, q + delta)
            if np.linalg.norm(trial) <= np.linalg.norm(r) or np.max(np.abs(delta)) < tolerance:
                break
            delta = delta / 2
        q, r = q + delta, trial
        if np.max(np.abs(delta)) < tolerance:
            break
    r = _forces(model, data, q)
    return Equilibrium(qpos=q, residual=float(np.max(np.abs(r))), iterations=iteration,
                       contacts=int(data.ncon))


def settle(model, data, speed: float = 1e-6, max_time_s: float = 10.0) -> float:
    """Step from ``data``'s state until every joint speed is below ``speed``; the time it took (s).

    Raises RuntimeError if it does not settle within ``max_time_s``.
    """
    import mujoco

    while data.time < max_time_s:
        mujoco.mj_step(model, data)
        if np.max(np.abs(data.qvel)) < speed:
            return float(data.time)
    raise RuntimeError(f"did not settle below {speed:g} rad/s in {max_time_s:g} s")


def flexure_hinges(model, finger: str) -> dict[int, list[int]]:
    """Joint index -> the qpos addresses of its hinges, proximal first (by name)."""
    import mujoco

    joints: dict[int, list[tuple[int, int]]] = {}
    for j in range(model.njnt):
        match = _HINGE.match(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or "")
        if match and match["finger"] == finger:
            joints.setdefault(int(match["joint"]), []).append((int(match["hinge"]),
                                                               int(model.jnt_qposadr[j])))
    return {k: [adr for _, adr in sorted(v)] for k, v in sorted(joints.items())}


@dataclass(frozen=True, eq=False)
class FingerState:
    angle_rad: np.ndarray  # per flexure, the sum of its hinge angles
    fingertip_mm: np.ndarray  # (x, y, z) in the finger's base frame
    tendon_mm: float  # the tendon's length


def finger_state(model, data, finger: str) -> FingerState:
    """What fabgen predicts, read from ``data`` (after :func:`equilibrium` or a step)."""
    hinges = flexure_hinges(model, finger)
    angles = np.array([data.qpos[adr].sum() for adr in hinges.values()])
    base = data.body(f"{finger}/link-00-base")
    tip = data.site(f"{finger}/fingertip").xpos
    local = base.xmat.reshape(3, 3).T @ (tip - base.xpos)
    return FingerState(angle_rad=angles, fingertip_mm=local * 1000.0,
                       tendon_mm=float(data.tendon(f"{finger}/tendon").length[0]) * 1000.0)


@dataclass(frozen=True, eq=False)
class Agreement:
    """How far MuJoCo's equilibria are from fabgen's statics, at each force."""

    force_n: np.ndarray  # (F,)
    joint_error_rad: np.ndarray  # (F, n): summed hinge angle - fabgen's joint angle
    fingertip_error_mm: np.ndarray  # (F,): distance in the bending plane
    travel_error: np.ndarray  # (F,): tendon shortening / fabgen's - 1
    contacts: int  # most contacts at any equilibrium
    residual: float  # largest force left, N·m

    @property
    def worst_joint_rad(self) -> float:
        return float(np.max(np.abs(self.joint_error_rad)))

    @property
    def worst_fingertip_mm(self) -> float:
        return float(np.max(self.fingertip_error_mm))

    @property
    def worst_travel(self) -> float:
        return float(np.max(np.abs(self.travel_error)))


def fabgen_statics(manifest, force_n):
    """fabgen's joint angles (F, n), fingertip (F, 2, mm) and tendon shortening (F,, mm) at ``force_n``.

    With the finger's weight where the manifest has gravity (``loads``: its bodies, as the MJCF's).
    With the exact tendon model, eq. (10), whatever the design's: the MJCF's
    tendon is the real one, straight between the link faces. (A design with
    ``tendon_model: linear`` was predicted with eq. (12); MuJoCo then shows
    what that model leaves out.)
    """
    from ..enums import TendonModel
    from ..mechanics.chain import Chain
    from ..mechanics.statics import solve_joint_angles_rad

    chain = Chain.of([p.shape.length_mm for p in manifest.flexure_parts],
                     [p.shape.tendon_offset_mm for p in manifest.link_parts[1:]],
                     [p.shape.length_mm for p in manifest.link_parts[1:]], TendonModel.EXACT)
    loads = manifest.loads
    if loads is not None and loads.gravity_m_per_s2 is not None:  # the finger's weight, held so
        from ..mechanics.gravity import FingerMasses, Gravity

        bodies = loads.bodies
        chain = chain.replaced(gravity=Gravity(loads.gravity_m_per_s2, FingerMasses(
            bodies.link_mass_g, bodies.link_com_mm, bodies.arc_mass_g)))
    sides = np.array([int(s) for s in manifest.sides], dtype=float)
    k = np.array([j.stiffness_quantised_nmm_per_rad for j in manifest.joints])
    q = solve_joint_angles_rad(chain, k, sides, np.asarray(force_n, dtype=float))
    return q, chain.tip_pose_mm(q)[0], chain.tendon_shortening_mm(q, sides).sum(axis=1)


def agreement(model, data, manifest, force_n) -> Agreement:
    """MuJoCo's equilibria at each of ``force_n`` (ascending) against fabgen's statics.

    Other fingers of a hand file are left unpulled. Each force starts from the
    previous equilibrium.
    """
    finger = manifest.finger
    for name in (model.actuator(i).name for i in range(model.nu)):
        data.actuator(name).ctrl[0] = 0.0
    rest = equilibrium(model, data)
    rest_length = finger_state(model, data, finger).tendon_mm
    q_ref, tip_ref, travel_ref = fabgen_statics(manifest, force_n)
    joints, tips, travels, contacts, residual = [], [], [], rest.contacts, rest.residual
    qpos = rest.qpos
    for f in force_n:
        set_pull(model, data, finger, float(f))
        found = equilibrium(model, data, qpos)
        qpos, contacts, residual = found.qpos, max(contacts, found.contacts), max(residual, found.residual)
        state = finger_state(model, data, finger)
        joints.append(state.angle_rad)
        tips.append(state.fingertip_mm[:2])
        travels.append(rest_length - state.tendon_mm)
    set_pull(model, data, finger, 0.0)
    return Agreement(force_n=np.asarray(force_n, dtype=float), joint_error_rad=np.array(joints) - q_ref,
                     fingertip_error_mm=np.linalg.norm(np.array(tips) - tip_ref, axis=1),
                     travel_error=np.array(travels) / travel_ref - 1.0, contacts=contacts,
                     residual=residual)
