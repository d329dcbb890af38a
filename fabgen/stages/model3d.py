"""The 3-D stage of ``fabgen generate``: wing.glb and wing.stl from the placed solids, and
fit.json with the fit check's findings."""

from __future__ import annotations

import numpy as np

from fabgen.io.mesh import NamedMesh, write_glb, write_stl
from fabgen.joints import JointSet
from fabgen.model3d import FitReport, PlacedWing
from fabgen.stages.output import Stage


def meshes(placed: PlacedWing) -> list[NamedMesh]:
    """One named mesh per solid (part instances, then the tube and the tip cap)."""
    out = []
    for name, kind, solid in zip(placed.names, placed.kinds, placed.solids):
        m = solid.to_mesh()
        out.append(NamedMesh(name=name, kind=kind,
                             vertices=np.asarray(m.vert_properties[:, :3], dtype=np.float64),
                             faces=np.asarray(m.tri_verts, dtype=np.int64)))
    return out


def joints_record(joints: JointSet) -> dict:
    """joints.json: every joint record (kind, parts, position [mm], hardware, sizes), and the
    counts per kind and of hardware."""
    return {
        "units": "mm", "frame": "wing frame: x chordwise, y spanwise from the root, z up",
        "counts": joints.count(), "hardware": joints.hardware_count(),
        "joints": [{"kind": r.kind.value, "parts": list(r.parts),
                    "position_mm": [round(v, 6) for v in r.position_mm], "hardware": r.hardware,
                    "sizes": {k: round(v, 6) for k, v in r.sizes}} for r in joints.records()],
    }


def write_model3d(stage: Stage, placed: PlacedWing, fit: FitReport,
                  extra: tuple[NamedMesh, ...] = (),
                  joints: JointSet | None = None, pictures: bool = False,
                  thickness_mm: float | None = None) -> tuple[str, ...]:
    """Write wing.glb, wing.stl, fit.json and (given ``joints``) joints.json; return their
    names. ``extra`` meshes (the skin, :func:`fabgen.skin.skin_node`) go into wing.glb only (a
    film surface is no solid). With ``pictures`` (and ``joints``, ``thickness_mm``), a snap-fit
    crossing as placed: ``preview/joints/snap-fit.png``
    (:func:`fabgen.stages.joint_pictures.snap_fit_picture`)."""
    mesh_list = meshes(placed)
    write_glb(stage.path("wing.glb"), mesh_list + list(extra))
    write_stl(stage.path("wing.stl"), mesh_list)
    stage.write_json("fit.json", fit.record())
    if joints is None:
        return ("wing.glb", "wing.stl", "fit.json")
    stage.write_json("joints.json", joints_record(joints))
    names = ("wing.glb", "wing.stl", "fit.json", "joints.json")
    if pictures and thickness_mm is not None:
        from fabgen.stages.joint_pictures import snap_fit_picture

        if snap_fit_picture(stage.path("preview/joints/snap-fit.png"), placed, joints,
                            thickness_mm):
            names += ("preview/joints/snap-fit.png",)
    return names


def report_fit(fit: FitReport, limit: int = 20) -> None:
    """The fit check's failures on stderr (the commands then exit 1, files kept)."""
    import sys

    print(f"fabgen: fit check failed: {fit.summary()}", file=sys.stderr)
    for f in fit.findings[:limit]:
        print(f"fabgen:   {f.message()}", file=sys.stderr)
    if len(fit.findings) > limit:
        print(f"fabgen:   ... and {len(fit.findings) - limit} more (fit.json)", file=sys.stderr)
    if fit.components != 1:
        print(f"fabgen:   the parts fall into {fit.components} unconnected pieces",
              file=sys.stderr)
