"""Mesh codec: GLB (one named mesh per part instance, coloured by kind) and binary STL.

Takes plain arrays (vertices (n, 3) float64 [mm] in the wing's axes: x chordwise, y spanwise,
z up; faces (m, 3) int64) and writes files with trimesh; knows nothing else of wings. Output is
deterministic: nodes in the given order, fixed colours, no timestamps.

Each format keeps its own convention:

* **GLB** is glTF 2.0: metres, +Y up, right-handed. The wing's (x, y, z) [mm] are written as
  (x, z, -y) / 1000 [m], so Blender, three.js and online viewers open the wing the right size
  and upright. Every part node is a child of one root node ``wing`` whose ``extras`` record
  the wing's own axes and the matrix back to them (:data:`GLTF_FROM_WING`); :func:`read_glb`
  undoes it.
* **STL** has no units: millimetres in the wing's axes (z up), as CAD and slicers expect.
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
    "rib_inner": (225, 120, 110, 255), "stringer_inner": (110, 155, 225, 255),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class NamedMesh:
    """One mesh: name, kind (for its colour), vertices (n, 3) [mm], faces (m, 3)."""

    name: str
    kind: str
    vertices: np.ndarray
    faces: np.ndarray


#: (3, 3) rotation from the wing's axes (x chord, y span, z up) to glTF's (+Y up): (x, z, -y)
GLTF_FROM_WING = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
#: metres per millimetre
M_PER_MM = 1e-3


def _root_extras() -> dict:
    """The root node's record of the conventions: units, up axis, the wing's axes as glTF
    vectors, and the 4 x 4 matrix (row-major) from glTF metres back to the wing's mm."""
    back = np.eye(4)
    back[:3, :3] = GLTF_FROM_WING.T / M_PER_MM
    return {"units": "m", "up": "+Y", "source_units": "mm",
            "wing_axes_in_gltf": {"x (chordwise, leading edge to trailing)": [1, 0, 0],
                                  "y (spanwise, root to tip)": [0, 0, -1],
                                  "z (up)": [0, 1, 0]},
            "wing_mm_from_gltf_m": back.tolist()}


def _under_wing_root(tree: dict) -> None:
    """Put every top-level node under one root node ``wing`` carrying :func:`_root_extras`
    (a trimesh tree post-processor, in place)."""
    scene = tree["scenes"][tree.get("scene", 0)]
    tree["nodes"].append({"name": "wing", "children": list(scene.get("nodes", [])),
                          "extras": _root_extras()})
    scene["nodes"] = [len(tree["nodes"]) - 1]


def _trimesh(m: NamedMesh, to_gltf: bool = False):
    import trimesh

    vertices = np.asarray(m.vertices, dtype=np.float64)
    if to_gltf:
        vertices = vertices @ GLTF_FROM_WING.T * M_PER_MM
    mesh = trimesh.Trimesh(vertices=vertices, faces=m.faces, process=False)
    rgba = np.array(KIND_COLOURS.get(m.kind, (128, 128, 128, 255)), dtype=np.uint8)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=np.tile(rgba, (len(m.faces), 1)))
    return mesh


def write_glb(path: str | Path, meshes: Sequence[NamedMesh]) -> None:
    """A binary glTF scene, one node and mesh per entry, named by ``name``, in metres with +Y
    up under a root node ``wing`` (module docstring)."""
    import trimesh
    from trimesh.exchange.gltf import export_glb

    scene = trimesh.Scene()
    for m in meshes:
        scene.add_geometry(_trimesh(m, to_gltf=True), geom_name=m.name, node_name=m.name)
    Path(path).write_bytes(export_glb(scene, tree_postprocessor=_under_wing_root))


def write_stl(path: str | Path, meshes: Sequence[NamedMesh]) -> None:
    """One binary STL of every mesh together [mm]."""
    import trimesh

    merged = trimesh.util.concatenate([trimesh.Trimesh(vertices=m.vertices, faces=m.faces,
                                                       process=False) for m in meshes])
    Path(path).write_bytes(merged.export(file_type="stl"))


def read_glb(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{part node name: (vertices [mm] in the wing's axes, faces)}: the scene's world frame (glTF
    metres, +Y up) taken back by :data:`GLTF_FROM_WING`."""
    import trimesh

    scene = trimesh.load(str(path), file_type="glb", force="scene")
    out = {}
    for node in scene.graph.nodes_geometry:
        transform, geom = scene.graph[node]
        mesh = scene.geometry[geom].copy()
        mesh.apply_transform(transform)
        wing_mm = np.asarray(mesh.vertices) @ GLTF_FROM_WING / M_PER_MM
        out[node] = (wing_mm, np.asarray(mesh.faces))
    return out
