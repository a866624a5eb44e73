"""A finger's assembled parts as one glTF binary (GLB) scene, coloured by material: trimesh's scene export.

trimesh is imported here only, when a GLB is made (about 1 s of import,
``fabgen report`` or ``build --report`` pay it). Each part is a mesh node under
a group node (``rest``, ``full force``), with a PBR material per print
material, so any glTF viewer shows ABS and TPU apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

#: base colour (RGBA, 0-255) of each print material
COLOURS = {"ABS": (214, 220, 228, 255), "TPU": (255, 140, 40, 255)}


@dataclass(frozen=True, eq=False)
class SceneNode:
    """One placed part: its mesh (already in the scene's frame, mm), its material and its group."""

    name: str
    vertices_mm: np.ndarray
    faces: np.ndarray
    material: str  # "ABS" or "TPU"
    group: str


def export_glb(nodes: Sequence[SceneNode]) -> bytes:
    """The nodes as a GLB (bytes): one mesh node per part under its group's node, y up in glTF's sense."""
    import trimesh
    from trimesh.visual.material import PBRMaterial

    materials = {name: PBRMaterial(name=name, baseColorFactor=rgba, metallicFactor=0.0, roughnessFactor=0.8)
                 for name, rgba in COLOURS.items()}
    scene = trimesh.Scene()
    groups = {}
    for node in nodes:
        if node.group not in groups:
            groups[node.group] = node.group
            scene.graph.update(frame_to=node.group, frame_from=scene.graph.base_frame, matrix=np.eye(4))
        mesh = trimesh.Trimesh(vertices=np.asarray(node.vertices_mm, dtype=np.float64),
                               faces=np.asarray(node.faces, dtype=np.int64), process=False)
        mesh.visual = trimesh.visual.TextureVisuals(material=materials[node.material])
        scene.add_geometry(mesh, node_name=f"{node.group}/{node.name}", geom_name=f"{node.group}/{node.name}",
                           parent_node_name=node.group)
    return scene.export(file_type="glb")
