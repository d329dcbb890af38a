"""Mesh codec: GLB (one named mesh per part instance, coloured by kind) and binary STL.

Takes plain arrays (vertices (n, 3) float64 [mm], faces (m, 3) int64) and writes files with
trimesh; knows nothing of wings. Output is deterministic: nodes in the given order, fixed
colours, no timestamps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: RGBA per kind name (unknown kinds grey)
KIND_COLOURS = {
    "rib_upper": (200, 60, 50, 255), "rib_lower": (150, 40, 35, 255),
    "stringer_upper": (50, 110, 200, 255), "stringer_lower": (35, 80, 150, 255),
    "spar_sheet": (60, 160, 80, 255), "torque_tube": (70, 70, 70, 255),
    "tip_cap": (190, 150, 40, 255),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class NamedMesh:
    """One mesh: name, kind (for its colour), vertices (n, 3) [mm], faces (m, 3)."""

    name: str
    kind: str
    vertices: np.ndarray
    faces: np.ndarray


def _trimesh(m: NamedMesh):
    import trimesh

    mesh = trimesh.Trimesh(vertices=m.vertices, faces=m.faces, process=False)
    rgba = np.array(KIND_COLOURS.get(m.kind, (128, 128, 128, 255)), dtype=np.uint8)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=np.tile(rgba, (len(m.faces), 1)))
    return mesh


def write_glb(path: str | Path, meshes: Sequence[NamedMesh]) -> None:
    """A binary glTF scene, one node and mesh per entry, named by ``name`` (units mm)."""
    import trimesh

    scene = trimesh.Scene()
    for m in meshes:
        scene.add_geometry(_trimesh(m), geom_name=m.name, node_name=m.name)
    Path(path).write_bytes(scene.export(file_type="glb"))


def write_stl(path: str | Path, meshes: Sequence[NamedMesh]) -> None:
    """One binary STL of every mesh together [mm]."""
    import trimesh

    merged = trimesh.util.concatenate([trimesh.Trimesh(vertices=m.vertices, faces=m.faces,
                                                       process=False) for m in meshes])
    Path(path).write_bytes(merged.export(file_type="stl"))


def read_glb(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{node name: (vertices, faces)} in the scene's world frame [mm]."""
    import trimesh

    scene = trimesh.load(str(path), file_type="glb", force="scene")
    out = {}
    for node in scene.graph.nodes_geometry:
        transform, geom = scene.graph[node]
        mesh = scene.geometry[geom].copy()
        mesh.apply_transform(transform)
        out[node] = (np.asarray(mesh.vertices), np.asarray(mesh.faces))
    return out
