"""The fingers as MuJoCo models: ``<finger>/<finger>.xml`` and the hand ``<design>.xml``.

:func:`finger_mjcf` and :func:`hand_mjcf` turn manifests (as written) into
MJCF bytes through :mod:`fabgen.export.mjcf`; :mod:`.model` says how a finger
becomes bodies, hinges and a tendon, and why. Both are text: a build never
imports ``mujoco``. :mod:`.mujoco_statics` (which does, when called) finds a
model's static equilibrium under a tendon force, for the tests and examples.
"""

from __future__ import annotations

import numpy as np

from ..design import hinges_for
from ..export.mjcf import MjcfModel, export_mjcf
from ..manifest import FRAME, FingerManifest
from .model import (COUPLING_SOLIMP, COUPLING_SOLREF, DENSITY_KG_M3, GEOM_CLASSES, SITE_SIZE_M,
                    TIMESTEP_S, finger_model, rotation_quat, rpy_rotation)


def _comments(title: str, manifests, simulation) -> tuple[str, ...]:
    first = manifests[0].design
    hinges = ", ".join(f"{m.finger} {hinges_for(m.modules, simulation)}" for m in manifests)
    return (
        title,
        f"design {first.name} ({first.file}, sha256 {first.sha256})",
        "Units: m, kg, s, N, N·m/rad. Each finger's base frame: " + FRAME + "; z across the width.",
        f"Each flexure: N hinges of stiffness N k (N: {hinges}), springref 0, coupled to turn "
        "together, at the midpoints of N equal arc segments (k: the manifest's "
        "stiffness_quantised_nmm_per_rad / 1000).",
        "Pull a finger: set the ctrl of <finger>/pull to the tendon force in N (motor, gear -1).",
        f"Density ABS {DENSITY_KG_M3['abs']:g}, TPU {DENSITY_KG_M3['tpu']:g} kg/m³ (solid). Damping "
        "per hinge 2 N sqrt(k I), armature N k dt²: see fabgen.simulation.model.",
    )


def _model(name: str, comments, gravity, fingers) -> MjcfModel:
    return MjcfModel(name=name, comments=comments, timestep_s=TIMESTEP_S,
                     gravity_m_per_s2=tuple(float(g) for g in gravity), geom_classes=GEOM_CLASSES,
                     site_size_m=SITE_SIZE_M, meshes=tuple(m for f in fingers for m in f.meshes),
                     bodies=tuple(f.body for f in fingers), tendons=tuple(f.tendon for f in fingers),
                     motors=tuple(f.motor for f in fingers),
                     fingertips=tuple(f.fingertip for f in fingers),
                     couplings=tuple(c for f in fingers for c in f.couplings),
                     coupling_solref=COUPLING_SOLREF, coupling_solimp=COUPLING_SOLIMP)


def finger_mjcf(manifest: FingerManifest, simulation, mount, gravity_m_per_s2=(0.0, 0.0, 0.0)) -> bytes:
    """``<finger>.xml``: the finger alone, its base frame the world's (meshes in ``parts/``).

    ``gravity_m_per_s2``: the finger's ``loads.gravity`` in its base frame (off by default).
    """
    del mount  # the finger's own file is in its base frame
    parts = finger_model(manifest, hinges_for(manifest.modules, simulation), "")
    title = f"fabgen: finger {manifest.finger} for MuJoCo"
    return export_mjcf(_model(manifest.finger, _comments(title, [manifest], simulation),
                              np.asarray(gravity_m_per_s2, dtype=float), [parts]))


def hand_mjcf(name: str, manifests, simulation, mounts, gravity_m_per_s2=(0.0, 0.0, 0.0)) -> bytes:
    """``<design>.xml``: every finger, each base fixed at its ``mount`` (meshes in ``<finger>/parts/``);
    ``gravity_m_per_s2`` in the hand's frame (every finger's ``R g``: one vector,
    :func:`fabgen.design.loads.check_one_gravity`)."""
    parts = [finger_model(m, hinges_for(m.modules, simulation), f"{m.finger}/", mount.pos_mm,
                          rotation_quat(rpy_rotation(mount.rpy_deg)))
             for m, mount in zip(manifests, mounts)]
    title = f"fabgen: hand {name} for MuJoCo ({len(manifests)} finger(s))"
    return export_mjcf(_model(name, _comments(title, manifests, simulation),
                              np.asarray(gravity_m_per_s2, dtype=float), parts))


def _gravity(finger) -> np.ndarray:
    g = finger.loads.gravity
    return np.zeros(3) if g is None else np.asarray(g.acceleration_m_per_s2, dtype=float)


def simulation_files(design, manifests) -> dict[str, bytes]:
    """Every MuJoCo file of a design: ``<finger>/<finger>.xml`` per finger and ``<design>.xml``."""
    from ..design import mount_of

    mounts = [mount_of(design.fingers, i) for i in range(len(design.fingers))]
    files = {f"{m.finger}/{m.finger}.xml": finger_mjcf(m, design.simulation, mount, _gravity(f))
             for m, mount, f in zip(manifests, mounts, design.fingers)}
    hand = rpy_rotation(mounts[0].rpy_deg) @ _gravity(design.fingers[0])
    files[f"{design.name}.xml"] = hand_mjcf(design.name, manifests, design.simulation, mounts, hand)
    return files


__all__ = ["DENSITY_KG_M3", "TIMESTEP_S", "finger_mjcf", "hand_mjcf", "simulation_files"]
