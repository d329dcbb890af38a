"""Write what ``fabgen verify`` found: verify.json, verify.md, the frame models and pictures.

Into a :class:`fabgen.stages.output.Stage`:

* ``verify.json`` — :meth:`fabgen.analysis.VerifyResult.to_json` (SI units);
* ``verify.md`` — the table, the modes and the pictures;
* ``wing.3dd`` — the cantilever (root clamped, the tube free to turn in its root bearing) with the
  drive-torque and axial load cases and the modal block; ``wing-torsion.3dd`` — the torsion bench
  (the tube's root clamped too); ``wing-bend.3dd`` — the three-point bend. All are Frame3DD input
  files (SI) that ``fabgen solve`` re-runs;
* ``preview/verify-<case>.png`` and ``preview/verify-mode-<k>.png`` — deformed shapes and mode
  shapes (exaggerated) over the undeformed lattice.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

PLOT_CASES = ("bending", "torsion", "drive", "axial")


def format_table(result) -> str:
    """The summary table (figure, value, unit, requirement, pass/fail) as plain text."""
    b = result.bench
    req = {q.name: q for q in result.requirements}

    def limit(name, scale=1.0):
        q = req.get(name)
        if q is None or q.limit is None:
            return "-", "-"
        sign = "<=" if q.kind == "max" else ">="
        return f"{sign} {q.limit * scale:.4g}", "pass" if q.passed else "FAIL"

    rows = [
        ("mass: struts (the paper's count)", f"{result.struts_g:.4g}", "g", "-", "-"),
        ("mass: surface caps", f"{result.caps_g:.4g}", "g", "-", "-"),
        ("mass: joints (pads, nose, tail, bearings)",
         "-" if result.joints_g is None else f"{result.joints_g:.4g}", "g", "-", "-"),
        ("mass: lattice " + ("as cut" if result.outlines_g is not None else "(struts + caps)"),
         f"{result.lattice_g:.4g}", "g", *limit("lattice mass")),
        ("flexural modulus E_f", f"{b.flexural_modulus_pa / 1e6:.4g}", "MPa",
         *limit("flexural modulus", 1e-6)),
        ("torsional spring constant", f"{b.spring_constant_nm_per_rad:.4g}", "N m/rad",
         *limit("torsional spring constant")),
        ("drive stiffness (tip torque)", f"{b.drive_stiffness_nm_per_rad:.4g}", "N m/rad", "-", "-"),
        ("axial stiffness lattice", f"{b.lattice_axial_n_per_m:.3g}", "N/m", "-", "-"),
        *([] if b.tube_axial_n_per_m is None else [
            ("axial stiffness tube", f"{b.tube_axial_n_per_m:.3g}", "N/m", "-", "-")]),
        ("axial stiffness wing", f"{b.wing_axial_n_per_m:.3g}", "N/m", "-", "-"),
    ]
    check = req.get("outline mass / (struts + caps)")
    if check is not None and check.passed is False:  # an internal check: shown only if it fails
        rows.append(("internal check: cut parts hold every strut and cap",
                     f"{check.value:.3g}", "-", *_ratio_limit(check, result)))
    for m in result.modes:
        lim = limit("first natural frequency") if m.index == 1 else ("-", "-")
        rows.append((f"mode {m.index} ({m.label})", f"{m.frequency_hz:.4g}", "Hz", *lim))
    rows.append(("actuator margin", f"{result.actuator_margin:.3g}", "-", *limit("actuator margin")))
    rows += _flight_rows(result.flight, limit)
    head = ("figure", "value", "unit", "requirement", "result")
    widths = [max(len(str(r[i])) for r in rows + [head]) for i in range(5)]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(head), line(tuple("-" * w for w in widths))] + [line(r) for r in rows])


def _flight_rows(fl, limit) -> list[tuple]:
    """The skin, strength and buckling rows of :class:`fabgen.analysis.flight.FlightLoads`."""
    if fl is None:
        return []
    s = fl.skin
    rows = [(f"skin deflection ({s.panel_mm:.3g} mm panel, {s.panel_pressure_pa:.3g} Pa)",
             f"{s.panel_deflection_mm:.3g}", "mm", *limit("skin deflection", 1e3)),
            ("skin deflection, Navier plate (paper's Eq. 2)", f"{s.panel_navier_deflection_mm:.3g}",
             "mm", "-", "-"),
            ("pitch for one regular octahedron in the spar", f"{s.recommended_pitch_mm:.4g}", "mm",
             "-", "-")]
    worst_s = max(fl.cases, key=lambda c: max(c.stress_ratio, c.joint_ratio))
    worst_b = min(fl.cases, key=lambda c: c.buckling_factor)
    for c in fl.cases:
        rows += [(f"{c.name}: tip deflection / twist",
                  f"{c.tip_deflection_m * 1e3:.3g} / {np.degrees(c.tip_twist_rad):.3g}",
                  "mm / deg", "-", "-"),
                 (f"{c.name}: strut stress / strength, joint / zip tie",
                  f"{c.stress_ratio:.3g} / {c.joint_ratio:.3g}", "-",
                  *(limit("stress ratio") if c is worst_s else ("-", "-"))),
                 (f"{c.name}: buckling load factor", f"{c.buckling_factor:.3g}", "-",
                  *(limit("buckling factor") if c is worst_b else ("-", "-")))]
    return rows


def _ratio_limit(q, result) -> tuple[str, str]:
    """The outline-mass agreement: cut mass / (struts + caps) >= 1 - tolerance."""
    return f">= {q.limit:.3g}", "pass" if q.passed else "FAIL"


def _markdown(result, pictures: list[str]) -> str:
    rows = format_table(result).splitlines()
    cells = [r.split("  ") for r in rows]
    table = []
    for i, r in enumerate(rows):
        parts = [p.strip() for p in r.split("  ") if p.strip()]
        if i == 1:
            table.append("|---|---:|---|---|---|")
            continue
        table.append("| " + " | ".join(parts) + " |")
    del cells
    b = result.bench
    fr = result.frame
    root = ("the root face and the root rib clamped (the cantilever acts over the span less half a"
            " cell)" if fr.root_fixture.value == "rib" else
            "the root face's nodes clamped (at mid-height in a cuboct: a hinge line in bending)")
    cap = ("a cap plate joining the tube to every tip-rib node" if fr.tip_cap is not None
           and fr.tip_cap.value == "plate" else "the tube joined to the tip rib's four diamond nodes")
    lines = [
        f"# Verification: {result.name}", "",
        "Frame model of the wing's own lattice (the parts' nodes, struts and surface caps), "
        "SI units.",
        f"{result.frame.model.n_nodes} nodes, {result.frame.model.n_elements} elements "
        f"({'with' if result.frame.has_tube else 'without'} the torque tube).", "",
        *table, "",
        "## Load cases", "",
        f"* three-point bend: ends held vertically, {b.bend_force_n:g} N on the mid-span nodes "
        "(the central cell boundary, or the central rib for an odd cell count); "
        f"E_f = L^3 F / (4 w h^3 d) with L = {b.span_m:.4g} m, w = {b.width_m:.4g} m "
        f"(chord), h = {b.height_m:.4g} m (section thickness), d = {b.bend_deflection_m:.4g} m; "
        f"with the lattice's extents (w = {b.lattice_width_m:.4g} m, h = {b.lattice_height_m:.4g} m)"
        f" E_f = {b.flexural_modulus_lattice_pa / 1e6:.4g} MPa.",
        f"* root fixture (bench.root_fixture = {fr.root_fixture.value}): {root}"
        + ("" if fr.tip_cap is None else f"; tube tip (torque_tube.tip_cap = {fr.tip_cap.value}):"
           f" {cap}") + ".",
        f"* torsion: root held (the tube's root too: the servo holds it), "
        f"{b.torsion_force_n:g} N up at the tip trailing edge, "
        f"b = {b.lever_m:.4g} m from the tube axis, d = {b.torsion_deflection_m:.4g} m; "
        "tau = F b / arctan(d / b).",
        "* drive stiffness: a pure torque about the tube axis at the tip cap over the tip's twist, "
        "the tube free to turn at the root; the actuator check uses it (torque needed = drive "
        "stiffness x target twist).",
        "* axial: root held, force along the span on the tip face.",
        "* modes: root held, the tube free to turn at the root (the lattice's passive "
        "behaviour, as in the paper); consistent mass of struts, caps and tube, plus "
        f"{_g(result.joints_g)} of joint material at its nearest nodes, "
        f"{result.skin_g:.4g} g of skin and {result.hardware_g:.4g} g of hardware on the surface "
        "nodes (masses on held nodes do not move).", "",
        *_flight_markdown(result.flight),
        "## Mass", "",
        f"* struts (node-to-node lengths x section x density): {result.struts_g:.4g} g",
        f"* struts, the paper's convention (l = P sqrt(2)/2 each): "
        f"{result.struts_paper_convention_g:.4g} g",
        f"* surface caps of the rib and stringer parts (in the frame model): {result.caps_g:.4g} g",
        f"* cut outlines: {_g(result.outlines_g)}"
        + ("" if result.outlines_by_family_g is None else " (" + ", ".join(
            f"{k} {v:.4g} g" for k, v in result.outlines_by_family_g.items()) + ")"),
        f"* joint material in the outlines beyond struts and caps (pads, nose, tail, bearings): "
        f"{_g(result.joints_g)}",
        f"* torque tube {result.tube_g:.4g} g, skin {result.skin_g:.4g} g, "
        f"hardware {result.hardware_g:.4g} g; modal total {result.modal_total_g:.4g} g", "",
        "## Pictures", "",
    ]
    lines += [f"![{p}]({p})" for p in pictures]
    return "\n".join(lines) + "\n"


def _flight_markdown(fl) -> list[str]:
    """The flight-load paragraph of verify.md (:mod:`fabgen.analysis.flight`)."""
    if fl is None:
        return []
    s = fl.skin
    air = fl.case("flight")
    tw = fl.case("twist")
    return [
        "## Flight loads", "",
        f"* air: panel-method pressures (inviscid, no stall) on a lifting line, "
        f"{air.dynamic_pressure_pa:.4g} Pa at {air.alpha_deg:g} deg (Re = {fl.reynolds_number:.3g},"
        f" wing CL = {fl.wing_lift_coefficient:.3g}), lumped on the surface nodes: "
        f"{air.lift_n:.3g} N up on the half wing.",
        f"* skin: the {s.panel_mm:.3g} mm panel between the caps under {s.panel_pressure_pa:.3g} Pa"
        f" (the worst patch average, {s.panel_alpha_deg:g} deg) deflects "
        f"{s.panel_deflection_mm:.3g} mm as plate + membrane, {s.panel_navier_deflection_mm:.3g} mm"
        f" as the paper's Navier plate; one regular octahedron fits the spar at "
        f"{s.recommended_pitch_mm:.4g} mm pitch.",
        f"* twist: the actuator's {tw.torque_nm:.3g} N m nose down at the tip (drive stiffness x "
        "target twist); flight + twist: the air on the wing washed out by the target twist plus "
        "that torque. Root clamped, the tube free to turn at its root.",
        f"* strength: strut stress (|N|/A + |M|/S at the ends) over {fl.strength_pa / 1e6:.4g} MPa;"
        f" joint force (what one part family passes to the others at a node) over the "
        f"{fl.zip_tie_rating_n:.3g} N zip tie; buckling: linear, the near-critical struts split in"
        " two.", ""]


def _g(value: float | None) -> str:
    return "n/a (no parts made)" if value is None else f"{value:.4g} g"


def _segments(model, disp: np.ndarray | None, scale: float) -> np.ndarray:
    xyz = model.nodes if disp is None else model.nodes + scale * disp[:, :3]
    return xyz[model.elements] * 1e3  # mm


def _broken_line(seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, 2, 2) segments as one polyline's x and y with NaN breaks: one path to draw instead of
    one per segment (a line collection builds a path object for each)."""
    pts = np.concatenate([seg, np.full((len(seg), 1, 2), np.nan)], axis=1).reshape(-1, 2)
    return pts[:, 0], pts[:, 1]


def draw_shape(path: str | Path, model, disp: np.ndarray, title: str, *,
               loaded: np.ndarray | None = None, fraction: float = 0.06,
               modal: bool = False) -> None:
    """Deformed (dark) over undeformed (light) frame in three orthographic views — plan (span
    y across, chord x down), front (y, z) and section (x, z) — with supports (green), loaded
    nodes (magenta), a legend and the displacement scale; displacements scaled so the largest is
    ``fraction`` of the model's size. 2-D line collections, one per view and state."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    size = float(np.ptp(model.nodes, axis=0).max())
    peak = float(np.abs(disp[:, :3]).max())
    scale = fraction * size / peak if peak > 0 else 0.0
    before, after = _segments(model, None, 0), _segments(model, disp, scale)
    p = model.nodes * 1e3
    sup = np.flatnonzero(np.asarray(model.supports).any(axis=1))
    fig = plt.figure(figsize=(12, 6.4), dpi=100)
    grid = fig.add_gridspec(2, 2, width_ratios=(3.2, 1), height_ratios=(1.6, 1), left=0.06,
                            right=0.98, bottom=0.13, top=0.9, wspace=0.18, hspace=0.45)
    views = ((fig.add_subplot(grid[0, 0]), (1, 0), "plan (looking down)", True),
             (fig.add_subplot(grid[1, 0]), (1, 2), "front (looking aft; z not to scale)", False),
             (fig.add_subplot(grid[:, 1]), (0, 2), "section (looking outboard)", True))
    names = "xyz"
    for ax, (h, v), label, equal in views:
        ax.plot(*_broken_line(before[:, :, [h, v]]), color="#c6dbef", lw=0.6)
        ax.plot(*_broken_line(after[:, :, [h, v]]), color="#08306b", lw=0.7)
        if sup.size:
            ax.plot(p[sup, h], p[sup, v], "s", color="#2ca02c", ms=3, ls="none")
        if loaded is not None and len(loaded):
            ax.plot(p[loaded, h], p[loaded, v], "o", color="#e7298a", ms=4, ls="none")
        both = np.concatenate([before, after]).reshape(-1, 3)
        lo, hi = both.min(axis=0), both.max(axis=0)
        pad = 0.04 * max(hi[h] - lo[h], hi[v] - lo[v], 1e-9)
        if equal:  # the limits follow the data and the aspect
            ax.update_datalim([(lo[h] - pad, lo[v] - pad), (hi[h] + pad, hi[v] + pad)])
            ax.autoscale_view()
            ax.set_aspect("equal", adjustable="datalim")
        else:
            ax.set_xlim(lo[h] - pad, hi[h] + pad)
            ax.set_ylim(lo[v] - pad, hi[v] + pad)
        if (h, v) == (1, 0):
            ax.invert_yaxis()  # leading edge up
        ax.set_xlabel(f"{names[h]} [mm]", fontsize=8)
        ax.set_ylabel(f"{names[v]} [mm]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(label, fontsize=9)
        ax.grid(True, lw=0.3, alpha=0.5)
    handles = [Line2D([], [], color="#c6dbef", lw=1.5, label="undeformed"),
               Line2D([], [], color="#08306b", lw=1.5,
                      label="mode shape" if modal else f"deformed (x{scale:.3g})")]
    if sup.size:
        handles.append(Line2D([], [], marker="s", color="#2ca02c", ls="none", label="supported nodes"))
    if loaded is not None and len(loaded):
        handles.append(Line2D([], [], marker="o", color="#e7298a", ls="none", label="loaded nodes"))
    fig.legend(handles=handles, loc="lower right", fontsize=8, ncols=2, frameon=False)
    fig.suptitle(f"{title}   (" + (f"mode shape, largest motion drawn as {fraction:.0%} of the"
                                   " wing" if modal else f"largest displacement {peak * 1e3:.3g}"
                                   f" mm, drawn x{scale:.3g}") + ")", fontsize=10)
    # fixed margins: no tight_layout pass; zlib level 3 (a third of the default's time)
    fig.savefig(path, metadata={"Software": None}, pil_kwargs={"compress_level": 3})
    plt.close(fig)


def write_frame3dd(stage, result) -> list[str]:
    """wing.3dd (root clamped, tube free to turn: drive torque, axial + modes), wing-torsion.3dd
    (tube held at the root) and wing-bend.3dd (three-point bend); returns the relative paths."""
    from fabgen.io.frame3dd import ModalSettings, write_3dd

    cases = {c.name: c for c in result.bench.cases}
    write_3dd(stage.path("wing.3dd"), result.modal_model,
              [cases["drive"].load, cases["axial"].load],
              modal=ModalSettings(n_modes=len(result.modes), lumped=False, tol=1e-9),
              title=f"fabgen {result.name}: cantilever, tube free at the root (drive torque, axial)"
                    " + modes, SI")
    write_3dd(stage.path("wing-torsion.3dd"), cases["torsion"].model, [cases["torsion"].load],
              title=f"fabgen {result.name}: torsion bench, root and tube root clamped, SI")
    write_3dd(stage.path("wing-bend.3dd"), cases["bending"].model, [cases["bending"].load],
              title=f"fabgen {result.name}: three-point bend, SI")
    return ["wing.3dd", "wing-torsion.3dd", "wing-bend.3dd"]


def picture_jobs(stage, result) -> list[tuple[str, Callable[[], None]]]:
    """Every verify picture as (relative path, a call that draws it): deformed shapes of the
    bench cases, mode shapes, and the flight pictures when there are flight loads."""
    from fabgen.stages.flight_pictures import flight_jobs

    cases = {c.name: c for c in result.bench.cases}
    jobs = []
    for name in PLOT_CASES:
        c = cases[name]
        rel = f"preview/verify-{name}.png"
        jobs.append((rel, partial(draw_shape, stage.path(rel), c.model, c.displacements,
                                  f"{result.name}: {c.load.name}", loaded=c.loaded_nodes)))
    for m, shape in zip(result.modes, result.mode_shapes):
        rel = f"preview/verify-mode-{m.index}.png"
        jobs.append((rel, partial(draw_shape, stage.path(rel), result.modal_model, shape,
                                  f"{result.name}: mode {m.index}, {m.frequency_hz:.3g} Hz,"
                                  f" {m.label}", modal=True)))
    return jobs + flight_jobs(stage, result)


def _draw_all(jobs) -> None:
    for _, draw in jobs:
        draw()


def write_verify(stage, result, *, pictures: bool = True, processes: int = 1) -> list[str]:
    """Write verify.json, verify.md, the .3dd models and preview PNGs into ``stage``; with
    ``processes`` = 2 every other picture is drawn by a forked child (the same files)."""
    from fabgen.isolated import start_isolated

    files = write_frame3dd(stage, result)
    pics = []
    if pictures:
        jobs = picture_jobs(stage, result)
        pics = [rel for rel, _ in jobs]
        if processes > 1 and len(jobs) > 1:
            with start_isolated(_draw_all, jobs[1::2]) as other:
                _draw_all(jobs[::2])
                other.result()
        else:
            _draw_all(jobs)
    stage.write_json("verify.json", result.to_json())
    stage.write_text("verify.md", _markdown(result, pics))
    return files + pics + ["verify.json", "verify.md"]
