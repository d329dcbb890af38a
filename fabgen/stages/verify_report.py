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
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

PLOT_CASES = ("bending", "torsion", "drive", "axial")


def _ideal_rows(b, ideal) -> list[tuple]:
    """The ideal lattice's E_f and torsion (its nodes rigid) beside the wing's as built."""
    if ideal is None:
        return []
    e, k = ideal.flexural_modulus_pa, ideal.spring_constant_nm_per_rad
    return [("ideal lattice (rigid nodes): E_f / torsion", f"{e / 1e6:.4g} / {k:.4g}",
             "MPa / N m/rad", "-", "-"),
            ("as built / ideal: E_f / torsion",
             f"{b.flexural_modulus_pa / e:.3f} / {b.spring_constant_nm_per_rad / k:.3f}", "-",
             "-", "-")]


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
        ("mass: joints (pads, snap-fits, nose, tail, bearings)",
         "-" if result.joints_g is None else f"{result.joints_g:.4g}", "g", "-", "-"),
        ("mass: lattice " + ("as cut" if result.outlines_g is not None else "(struts + caps)"),
         f"{result.lattice_g:.4g}", "g", *limit("lattice mass")),
        ("flexural modulus E_f", f"{b.flexural_modulus_pa / 1e6:.4g}", "MPa",
         *limit("flexural modulus", 1e-6)),
        ("torsional spring constant", f"{b.spring_constant_nm_per_rad:.4g}", "N m/rad",
         *limit("torsional spring constant")),
        ("drive stiffness (tip torque)", f"{b.drive_stiffness_nm_per_rad:.4g}", "N m/rad", "-", "-"),
        *_ideal_rows(b, result.ideal_bench),
        ("axial stiffness lattice", f"{b.lattice_axial_n_per_m:.3g}", "N/m", "-", "-"),
        *([] if b.tube_axial_n_per_m is None else [
            ("axial stiffness tube", f"{b.tube_axial_n_per_m:.3g}", "N/m", "-", "-")]),
        ("axial stiffness wing", f"{b.wing_axial_n_per_m:.3g}", "N/m", "-", "-"),
    ]
    if result.released_crossings:
        rows.append(("crossings not seated (released in the frame)",
                     f"{result.released_crossings}", "-", "-", "-"))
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
    h = fl.strips
    rows = [("skin strip sag as held: pressed in / lifted",
             f"{h.pressure_sag_mm:.3g} / {h.suction_lift_mm:.3g}", "mm",
             *limit("skin deflection", 1e3)),
            ("skin strip: pull on one pin", f"{h.pin_pull_n:.3g}", "N", "-", "-"),
            ("skin film strain / yield (pretension + sag + twist)",
             f"{h.film_strain / h.yield_strain:.3g}", "-", *limit("skin film strain / yield")),
            (f"skin panel on four edges ({s.panel_mm:.3g} mm, {s.panel_pressure_pa:.3g} Pa)",
             f"{s.panel_deflection_mm:.3g}", "mm", "-", "-"),
            ("skin deflection, Navier plate (paper's Eq. 2)", f"{s.panel_navier_deflection_mm:.3g}",
             "mm", "-", "-"),
            ("pitch for one regular octahedron in the spar", f"{s.recommended_pitch_mm:.4g}", "mm",
             "-", "-")]
    fos = fl.factor_of_safety
    worst_s, worst_t, worst_b = fl.strut_case, fl.tie_case, fl.buckling_case
    for c in fl.cases:
        rows += [(f"{c.name}: tip deflection / twist",
                  f"{c.tip_deflection_m * 1e3:.3g} / {np.degrees(c.tip_twist_rad):.3g}",
                  "mm / deg", "-", "-"),
                 (f"{c.name}: {fos:g} x strut stress / allowable"
                  f" ({'compression' if c.stress_in_compression else 'tension'})",
                  f"{c.stress_ratio:.3g}", "-",
                  *(limit(f"strut stress x {fos:g} / allowable") if c is worst_s
                    else ("-", "-"))),
                 (f"{c.name}: {fos:g} x tie load / rating",
                  f"{c.joint_ratio:.3g}", "-",
                  *(limit(f"tie load x {fos:g} / rating") if c is worst_t else ("-", "-"))),
                 (f"{c.name}: buckling load factor (as built)", f"{c.buckling_factor:.3g}", "-",
                  *(limit("buckling factor") if c is worst_b else ("-", "-")))]
    b = worst_b
    rows.append((f"{b.name}: weakest member's Euler factor, pinned / fixed",
                 f"{b.critical_pinned_factor:.3g} / {4 * b.critical_pinned_factor:.3g}", "-",
                 "-", "-"))
    return rows


def _ratio_limit(q, result) -> tuple[str, str]:
    """The outline-mass agreement: cut mass / (struts + caps) >= 1 - tolerance."""
    return f">= {q.limit:.3g}", "pass" if q.passed else "FAIL"


#: what each command's verify.md says of itself
_WRITTEN_BY = {
    "generate": "Written by `fabgen generate` with the package: the parts as cut, fitted and"
                " tied, checked with them.",
    "verify": "Written by `fabgen verify`: the same check `fabgen generate` runs (the parts as"
              " cut, fitted and tied), without writing the package.",
}


def _markdown(result, pictures: list[str], command: str = "verify") -> str:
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
        _WRITTEN_BY[command], "",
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
        "* drive stiffness: a pure torque about the tube axis at the tip cap over the tip rib's"
        " twist (the wing's: the tube's end turns further, by what the cap's tabs give), "
        "the tube free to turn at the root; the actuator check uses it (torque needed = drive "
        "stiffness x target twist).",
        "* axial: root held, force along the span on the tip face.",
        "* modes: root held, the tube free to turn at the root (the lattice's passive "
        "behaviour, as in the paper); consistent mass of struts, caps and tube, plus "
        f"{_g(result.joints_g)} of joint material at its nearest nodes, "
        f"{result.skin_g:.4g} g of skin on the surface nodes and {result.hardware_g:.4g} g of"
        " hardware (cable ties and pins at their joints' nodes, any other on the surface nodes;"
        " masses on held nodes do not move).", "",
        *_flight_markdown(result.flight),
        "## Mass", "",
        f"* struts (node-to-node lengths x section x density): {result.struts_g:.4g} g",
        f"* struts, the paper's convention (l = P sqrt(2)/2 each): "
        f"{result.struts_paper_convention_g:.4g} g",
        f"* surface caps of the rib and stringer parts (in the frame model): {result.caps_g:.4g} g",
        f"* cut outlines: {_g(result.outlines_g)}"
        + ("" if result.outlines_by_family_g is None else " (" + ", ".join(
            f"{k} {v:.4g} g" for k, v in result.outlines_by_family_g.items()) + ")"),
        f"* joint material in the outlines beyond struts and caps (pads, snap-fits, nose, tail, bearings): "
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
        f"* skin strips as held (tension {fl.strips.pretension_n_per_m:.4g} N/m): pressed onto the"
        f" stringer caps by {fl.strips.pressure_pa:.4g} Pa they sag"
        f" {fl.strips.pressure_sag_mm:.3g} mm over the {fl.strips.pressure_span_mm:.3g} mm between"
        f" caps; the suction less the wrap's hold (T x curvature), {fl.strips.suction_pa:.4g} Pa at"
        f" {fl.strips.lift_alpha_deg:.3g} deg, lifts them {fl.strips.suction_lift_mm:.3g} mm"
        f" between pins {fl.strips.suction_span_mm:.3g} mm apart and pulls"
        f" {fl.strips.pin_pull_n:.3g} N on a pin; film strain {fl.strips.film_strain:.3%}"
        f" (yield {fl.strips.yield_strain:.3%}); a film bonded to the twisting surface would need"
        f" {_pct(fl.strips.bonded_strain)}, but the strips slide, pinned on their rib lines only.",
        f"* skin panel (the paper's sizing): the {s.panel_mm:.3g} mm panel between the caps under {s.panel_pressure_pa:.3g} Pa"
        f" (the worst patch average, {s.panel_alpha_deg:g} deg) deflects "
        f"{s.panel_deflection_mm:.3g} mm as plate + membrane, {s.panel_navier_deflection_mm:.3g} mm"
        f" as the paper's Navier plate; one regular octahedron fits the spar at "
        f"{s.recommended_pitch_mm:.4g} mm pitch.",
        f"* twist: the actuator's {tw.torque_nm:.3g} N m nose down at the tip (drive stiffness x "
        "target twist); flight + twist: the air on the wing washed out by the target twist plus "
        "that torque. Root clamped, the tube free to turn at its root.",
        f"* strength, with a factor of safety of {fl.factor_of_safety:g} on the loads: a strut's"
        " largest tensile fibre stress (N/A + |M|/S at the ends) over"
        f" {fl.tensile_strength_pa / 1e6:.4g} MPa and compressive over"
        f" {fl.compressive_strength_pa / 1e6:.4g} MPa (material.*_strength_pa, ultimate); a"
        " tied foot's band load (as built; else the force one part family passes to the"
        f" others) over the {fl.zip_tie_rating_n:.3g} N tie's breaking strength; buckling:"
        " linear, on the frame as built (each joint's rotations as its load path holds them),"
        " the near-critical struts split in two, at least the factor of safety; the weakest"
        " member's Euler factor with pinned ends is the bound for joints without moment"
        " continuity, 4x it with fixed ends.",
        "* always checked, whatever the spec's requirements: the struts, the ties, buckling and"
        " the actuator (requirements can only tighten these).", ""]


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3%}"


def _g(value: float | None) -> str:
    return "n/a (no parts made)" if value is None else f"{value:.4g} g"


#: the page of a shape picture [px]
SHAPE_WIDTH_PX = 1200
UNDEFORMED = "#a9cbe6"
DEFORMED = "#08306b"
SUPPORTED = "#2ca02c"
LOADED = "#e7298a"
_GRID = "#e8e8e8"
_FRAME = "#555555"
#: line widths [px]: equal, so a zero displacement covers the undeformed lattice exactly
_LINE_PX = 1.0
_NAMES = "xyz"


@dataclass(frozen=True, slots=True)
class _Panel:
    """One orthographic view: model axes ``h`` (across the page) and ``v`` (up the page; with
    ``stretch`` < 0 down) drawn through ``view``, a :class:`fabgen.stages.raster.View` over
    (h, v * stretch) [mm]: ``|stretch|`` is the vertical exaggeration (1: to scale)."""

    label: str
    h: int
    v: int
    stretch: float
    view: object  # raster.View
    bar: tuple[float, float, float, float]  # left x, y [px], length [mm], [px]
    vbar: tuple[float, float, float, float] | None  # x, bottom y [px], length [mm], [px]

    def px(self, xyz_mm: np.ndarray) -> np.ndarray:
        """(..., 3) [mm] -> (..., 2) page px."""
        p = np.asarray(xyz_mm, dtype=np.float64)
        flat = p.reshape(-1, 3)
        out = self.view.px(np.column_stack([flat[:, self.h], flat[:, self.v] * self.stretch]))
        return out.reshape(p.shape[:-1] + (2,))


def _nice_step(min_mm: float) -> float:
    """The smallest 1, 2 or 5 x 10^k not below ``min_mm`` [mm] (> 0): a tick spacing."""
    k = 10.0 ** np.floor(np.log10(min_mm))
    return float(next(k * m for m in (1, 2, 5, 10) if k * m >= min_mm * (1 - 1e-12)))


def _stretch_factor(fill: float) -> float:
    """The vertical exaggeration drawn: the largest of 1, 1.5, 2, 2.5, 3, 4, 5, 6, 8 x 10^k
    not above ``fill`` (what would fill the box), at least 1."""
    if not fill > 1:
        return 1.0
    k = 10.0 ** np.floor(np.log10(fill))
    return float(k * max(m for m in (1, 1.5, 2, 2.5, 3, 4, 5, 6, 8) if k * m <= fill * (1 + 1e-12)))


def _fit_panel(label: str, h: int, v: int, lo: np.ndarray, hi: np.ndarray,
               box: tuple[float, float, float, float], *, equal: bool, down: bool,
               font: float) -> tuple[_Panel, tuple[float, float, float, float]]:
    """A panel showing [lo, hi] [mm] of axes h, v in ``box`` (left, top, right, max bottom) [px]:
    equal aspect (the box's height shrinks to the drawing, its width fills) or, with ``equal``
    False, the vertical stretched by a round factor to fill the box; returns it and its frame."""
    from fabgen.stages.raster import View

    left, top, right, bottom = box
    wh, wv = max(hi[h] - lo[h], 1e-9), max(hi[v] - lo[v], 1e-9)
    if equal:
        pad = 0.04 * max(wh, wv)
        ph, pv = pad, pad
    else:
        ph, pv = 0.03 * wh, 0.08 * wv
    wh, wv = wh + 2 * ph, wv + 2 * pv
    s = min((right - left) / wh, (bottom - top) / wv)
    stretch = 1.0 if equal else _stretch_factor((bottom - top) / (wv * s))
    frame_h = min(bottom - top, wv * s * stretch)
    sign = -1.0 if down else 1.0
    v_lo, v_hi = sorted((sign * stretch * (lo[v] - pv), sign * stretch * (hi[v] + pv)))
    frame = (left, top, right, top + frame_h)
    view = View.fit((lo[h] - ph, v_lo, hi[h] + ph, v_hi), frame, grow=True)
    bar_y = frame[3] + 2.9 * font
    vbar = None if stretch == 1.0 else (right + 0.8 * font, frame[3], 0.0, 0.0)
    return _Panel(label, h, v, sign * stretch, view, (left, bar_y, 0.0, 0.0), vbar), frame


def _axes(pic, panel: _Panel, frame, font: float) -> None:
    """Frame, light grid, ticks and tick labels in mm, the axis names and the scale bar(s)."""
    from fabgen.stages.raster import text_width

    view = panel.view
    left, top, right, bottom = frame
    grid, ticks = [], []
    # across: model axis h, page px/mm = view.scale
    step = _nice_step((text_width("-0000", font) + 1.5 * font) / view.scale)
    for t in np.arange(np.ceil(view.x0 / step), np.floor(view.x1 / step) + 1) * step:
        x = view.px(np.array([[t, 0.0]]))[0, 0]
        grid.append(np.array([[x, top], [x, bottom]]))
        ticks.append(np.array([[x, bottom], [x, bottom + 0.35 * font]]))
        pic.text(x, bottom + 0.45 * font, f"{round(t, 9) + 0.0:g}", size=font, anchor="ma")
    # up (or down): model axis v, page px/mm = view.scale * |stretch|
    vs = view.scale * abs(panel.stretch)
    step = _nice_step(2.2 * font / vs)
    a, b = sorted((view.y0 / panel.stretch, view.y1 / panel.stretch))
    widest = 0.0
    for t in np.arange(np.ceil(a / step), np.floor(b / step) + 1) * step:
        y = view.px(np.array([[view.x0, t * panel.stretch]]))[0, 1]
        grid.append(np.array([[left, y], [right, y]]))
        ticks.append(np.array([[left - 0.35 * font, y], [left, y]]))
        lab = f"{round(t, 9) + 0.0:g}"
        widest = max(widest, text_width(lab, font))
        pic.text(left - 0.5 * font, y, lab, size=font, anchor="rm")
    pic.polylines(grid, colour=_GRID, width=1.0)
    pic.polylines(ticks, colour=_FRAME, width=1.0)
    pic.text(right, panel.bar[1], f"{_NAMES[panel.h]} [mm]", size=font, anchor="rm")
    pic.text(left - 0.5 * font - widest - 0.5 * font, (top + bottom) / 2,
             f"{_NAMES[panel.v]} [mm]", size=font, anchor="md", vertical=True)
    pic.text(left, top - 0.5 * font, panel.label, size=1.15 * font, anchor="ls")


def _shape_picture(model, disp: np.ndarray, title: str, *, loaded: np.ndarray | None = None,
                   fraction: float = 0.06, modal: bool = False):
    """The shape picture: (:class:`fabgen.stages.raster.Picture`, its panels plan, front,
    section, the displacement scale drawn)."""
    from fabgen.stages.raster import Picture

    nodes = np.asarray(model.nodes, dtype=np.float64)
    size = float(np.ptp(nodes, axis=0).max())
    peak = float(np.abs(disp[:, :3]).max())
    scale = fraction * size / peak if peak > 0 else 0.0
    before = nodes * 1e3  # mm
    after = (nodes + scale * np.asarray(disp, dtype=np.float64)[:, :3]) * 1e3
    both = np.concatenate([before, after])
    lo, hi = both.min(axis=0), both.max(axis=0)
    sup = np.flatnonzero(np.asarray(model.supports).any(axis=1))
    load = np.zeros(0, dtype=np.int64) if loaded is None else np.asarray(loaded, dtype=np.int64)
    elements = np.asarray(model.elements, dtype=np.int64)

    W, font = SHAPE_WIDTH_PX, 11.0
    left, split, right_l, right = 72.0, 790.0, 880.0, W - 16.0
    top = 62.0
    plan, plan_f = _fit_panel("plan (looking down; leading edge up)", 1, 0, lo, hi,
                              (left, top, split, top + 270), equal=True, down=True, font=font)
    ftop = plan_f[3] + 6.2 * font
    front, front_f = _fit_panel("front (looking aft)", 1, 2, lo, hi,
                                (left, ftop, split, ftop + 200), equal=False, down=False,
                                font=font)
    if front.stretch != 1.0:
        front = _Panel(f"front (looking aft; z drawn x{front.stretch:g}, not to scale)", 1, 2,
                       front.stretch, front.view, front.bar, front.vbar)
    section, section_f = _fit_panel("section (looking outboard)", 0, 2, lo, hi,
                                    (right_l, top, right, top + 340), equal=True, down=False,
                                    font=font)
    height = round(max(front_f[3], section_f[3] + 9 * font) + 4.4 * font)
    pic = Picture(W, height)
    pic.text(W / 2, 0.9 * font, f"{title}   (" + (
        f"mode shape, largest motion drawn as {fraction:.0%} of the wing" if modal
        else f"largest displacement {peak * 1e3:.3g} mm, drawn x{scale:.3g}") + ")",
        size=1.3 * font, anchor="ma")
    panels = []
    for panel, frame in ((plan, plan_f), (front, front_f), (section, section_f)):
        _axes(pic, panel, frame, font)
        for xyz, colour in ((before, UNDEFORMED), (after, DEFORMED)):
            pic.segments(panel.px(xyz[elements]), colour=colour, width=_LINE_PX)
        if sup.size:
            pic.squares(panel.px(after[sup]), 5.0, fill=SUPPORTED)
        if load.size:
            pic.circles(panel.px(after[load]), 3.2, colour=None, fill=LOADED)
        pic.rectangle(frame, colour=_FRAME, width=1.0)
        x, y = panel.bar[:2]
        mm, px = pic.scale_bar(panel.view, x, y, max_px=0.25 * (frame[2] - frame[0]), size=font)
        vbar = None
        if panel.vbar is not None:
            vx, vy = panel.vbar[:2]
            vmm, vpx = pic.vertical_scale_bar(
                vx, vy, px_per_mm=panel.view.scale * abs(panel.stretch),
                max_px=0.6 * (frame[3] - frame[1]), size=font, label="z {} mm")
            vbar = (vx, vy, vmm, vpx)
        panels.append(_Panel(panel.label, panel.h, panel.v, panel.stretch, panel.view,
                             (x, y, mm, px), vbar))
    _shape_legend(pic, right_l, section_f[3] + 5.5 * font, font, scale, modal,
                  bool(sup.size), bool(load.size))
    return pic, panels, scale


def _shape_legend(pic, x: float, y: float, font: float, scale: float, modal: bool,
                  supports: bool, loads: bool) -> None:
    """The key, one entry a line from (x, y) [px]: line samples and the two node markers."""
    sample = 2.6 * font
    entries = [("line", UNDEFORMED, "undeformed"),
               ("line", DEFORMED, "mode shape" if modal else f"deformed (x{scale:.3g})")]
    if supports:
        entries.append(("square", SUPPORTED, "supported nodes"))
    if loads:
        entries.append(("dot", LOADED, "loaded nodes"))
    for k, (kind, colour, label) in enumerate(entries):
        yk = y + 1.7 * font * k
        centre = np.array([[x + sample / 2, yk]])
        if kind == "line":
            pic.polylines([np.array([[x, yk], [x + sample, yk]])], colour=colour, width=2.0)
        elif kind == "square":
            pic.squares(centre, 7.0, fill=colour)
        else:
            pic.circles(centre, 4.0, colour=None, fill=colour)
        pic.text(x + sample + 0.7 * font, yk, label, size=font, anchor="lm")


def draw_shape(path: str | Path, model, disp: np.ndarray, title: str, *,
               loaded: np.ndarray | None = None, fraction: float = 0.06,
               modal: bool = False) -> None:
    """Deformed (dark) over undeformed (light) frame in three orthographic views — plan (span
    y across, chord x down: leading edge up), front (y, z; z exaggerated by a stated round
    factor, with its own vertical scale bar) and section (x, z) — each with axes and a scale
    bar in mm, supported nodes (green squares) and loaded nodes (magenta dots) where they are
    drawn, a legend and the displacement scale in the title; displacements scaled so the
    largest is ``fraction`` of the model's size. Drawn with :mod:`fabgen.stages.raster`
    (Pillow; no matplotlib), the same bytes on every run.

    model : a frame with ``nodes`` (n, 3) [m], ``elements`` (m, 2) node indices and
        ``supports`` (n, 6) bool; disp : (n, >= 3) [m]; loaded : node indices or None.
    """
    pic, _, _ = _shape_picture(model, disp, title, loaded=loaded, fraction=fraction,
                               modal=modal)
    pic.write_png(path)


def write_frame3dd(stage, result) -> list[str]:
    """wing.3dd (root clamped, tube free to turn: drive torque, axial + modes), wing-torsion.3dd
    (tube held at the root) and wing-bend.3dd (three-point bend); returns the relative paths."""
    from fabgen.analysis.connections import frame3dd_case
    from fabgen.io.frame3dd import ModalSettings, write_3dd

    cases = {c.name: c for c in result.bench.cases}
    frame = result.frame

    def title(text: str, state_of: str, note: str) -> str:
        return (f"fabgen {result.name}: {text}, SI" if not note else
                f"fabgen {result.name}: {text}, SI; as built, contacts converged for the"
                f" {state_of} case ({note})")

    model, loads, note = frame3dd_case(result.modal_model, frame, result.modal_contacts,
                                       [cases["drive"].load, cases["axial"].load])
    write_3dd(stage.path("wing.3dd"), model, loads,
              modal=ModalSettings(n_modes=len(result.modes), lumped=False, tol=1e-9),
              title=title("cantilever, tube free at the root (drive torque, axial) + modes",
                          "flight", note))
    for name, file, text in (("torsion", "wing-torsion.3dd",
                              "torsion bench, root and tube root clamped"),
                             ("bending", "wing-bend.3dd", "three-point bend")):
        model, loads, note = frame3dd_case(cases[name].model, frame, cases[name].contacts,
                                           [cases[name].load])
        write_3dd(stage.path(file), model, loads, title=title(text, name, note))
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


def write_verify(stage, result, *, pictures: bool = True, processes: int = 1,
                 command: str = "verify") -> list[str]:
    """Write verify.json, verify.md, the .3dd models and preview PNGs into ``stage``; with
    ``processes`` = 2 every other picture is drawn by a forked child (the same files).
    ``command``: the fabgen command writing it, named in verify.md's first lines so that two
    reports in one output tree (``generate``'s and a later ``verify``'s) say which is which."""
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
    stage.write_text("verify.md", _markdown(result, pics, command))
    return files + pics + ["verify.json", "verify.md"]
