"""The verify figures pinned (issue 17): the bench cases on frames with a textbook answer, and the
paper wing's figures against a small golden file reviewed by hand.

The bench cases of :mod:`fabgen.analysis.cases` (three-point bend, torsion with the trailing-edge
force, drive torque, axial) run on a prismatic beam dressed as a
:class:`~fabgen.analysis.frame.WingFrame`, with and without a torque tube and with either root
fixture. Euler-Bernoulli frame elements are exact at the nodes for nodal loads, so the figures
must equal the closed forms to the solver's round-off: they do to 3e-12 (rel); pinned at
``EXACT = 1e-9``.

The golden figures (``tests/data/golden/dmw-2017-verify.json``) are the ones that depend on the
lattice, the spec and the solver only, not on the part outlines (which change whenever someone
reshapes a part): the bench stiffnesses, the axial stiffnesses, the struts', caps', tube's and
skin's mass, and the first three modes of the frame without the parts' pads lumped on it (the
``verify`` command lumps them; its modes move with the outlines and are not pinned). The three
sparse backends (PARDISO, SuperLU, AMG-CG) agree on them to 1e-10 (rel), so they are pinned at
``SOLVED = 1e-8``; masses and lengths are sums and products, pinned at ``SUMMED = 1e-12``.
To regenerate after a deliberate change: ``python tests/test_bench_pinned.py --write``, then
review the diff by hand (tests/data/golden/README.md).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from fabgen.analysis.cases import bench_cases, bend_supports, cantilever_supports, section_twist
from fabgen.analysis.frame import ElementKind, WingFrame, rectangle_section
from fabgen.solver import FrameModel, solve_static
from fabgen.spec import RootFixture

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "golden" / "dmw-2017-verify.json"
EXACT = 1e-9  # closed forms on the beam frames (reached: 3e-12)
SOLVED = 1e-8  # solver figures of the paper wing (backends agree to 1e-10)
SUMMED = 1e-12  # masses and lengths

E, G, RHO = 27e9, 10e9, 1600.0
E_TUBE, G_TUBE = 70e9, 5e9
L, W, H = 0.8, 0.04, 0.02  # beam span, chordwise width, height [m]
X0, B, BF = 0.05, 0.15, 0.04  # the beam's axis x, the arms to the 'trailing' and 'leading edge' [m]
RIB = 4  # the beam node that is the root rib
N = 20  # beam elements
LATTICE_W, LATTICE_H = 0.03, 0.025  # deliberately not the beam's W, H [m]
I_ARM = 1e-8  # the arms' bending inertia, both planes [m^4]


def beam_frame(*, tube: bool = False, fixture: RootFixture = RootFixture.FACE
               ) -> tuple[WingFrame, dict]:
    """A beam along y at x = X0 (N elements, W x H rectangle) with stiff arms (I_ARM) from its
    root to x = X0 + B (node N + 2), from its tip to the 'trailing edge' x = X0 + B (node N + 1)
    and to the 'leading edge' x = X0 - BF (node N + 3), dressed as a WingFrame; tip_nodes = the
    beam's tip, the root rib = beam node RIB (clamped with ``fixture`` RIB only). tube: a round
    tube on the same axis from its own root node to the beam's tip node (10 elements; the tip
    cap is that shared node)."""
    s = rectangle_section(W, H)
    y = np.linspace(0.0, L, N + 1)
    nodes = [np.column_stack([np.full(N + 1, X0), y, np.zeros(N + 1)]),
             [[X0 + B, L, 0.0], [X0 + B, 0.0, 0.0], [X0 - BF, L, 0.0]]]
    el = [np.column_stack([np.arange(N), np.arange(1, N + 1)]), [[N, N + 1], [0, N + 2], [N, N + 3]]]
    a, j, iy, iz = [s["area"]] * N + [1e-3] * 3, [s["torsion_j"]] * N + [1e-8] * 3, \
        [s["inertia_y"]] * N + [I_ARM] * 3, [s["inertia_z"]] * N + [I_ARM] * 3
    ee, gg, kind = [E] * (N + 3), [G] * (N + 3), [ElementKind.STRUT] * (N + 3)
    n_lat = N + 4
    tube_nodes = np.zeros(0, np.int64)
    ro, ri = 0.006, 0.005
    t = {"area": math.pi * (ro**2 - ri**2), "inertia": math.pi * (ro**4 - ri**4) / 4}
    if tube:
        m = 10
        yt = np.linspace(0.0, L, m + 1)[:-1]
        nodes.append(np.column_stack([np.full(m, X0), yt, np.zeros(m)]))
        tube_nodes = np.r_[n_lat + np.arange(m), N]
        el.append(np.column_stack([tube_nodes[:-1], tube_nodes[1:]]))
        a += [t["area"]] * m
        j += [2 * t["inertia"]] * m
        iy += [t["inertia"]] * m
        iz += [t["inertia"]] * m
        ee += [E_TUBE] * m
        gg += [G_TUBE] * m
        kind += [ElementKind.TUBE] * m
    nodes, el = np.vstack(nodes), np.vstack(el)
    model = FrameModel(nodes=nodes, elements=el, youngs_modulus=np.array(ee),
                       shear_modulus=np.array(gg), area=np.array(a), torsion_j=np.array(j),
                       inertia_y=np.array(iy), inertia_z=np.array(iz), density=RHO,
                       supports=np.zeros((len(nodes), 6), bool))
    none = np.zeros(0, np.int64)
    frame = WingFrame(
        model=model, kind=np.array(kind, np.int8), n_lattice_nodes=n_lat, tube_nodes=tube_nodes,
        root_nodes=np.array([0, N + 2]), root_rib_nodes=np.array([RIB]), root_fixture=fixture,
        tip_cap=None, tip_nodes=np.array([N]), centre_nodes=np.array([N // 2]), te_node=N + 1,
        tip_section_nodes=np.array([N + 1, N, N + 3]),  # not in x order: le is found, not first
        surface_nodes=none, axis_x_m=X0, axis_z_m=0.0, span_m=L, width_m=W, height_m=H,
        lattice_width_m=LATTICE_W, lattice_height_m=LATTICE_H, tube_length_m=L if tube else 0.0,
        strut_mass_kg=0.0, cap_mass_kg=0.0, joint_mass_kg=0.0, tube_mass_kg=0.0,
        skin_mass_kg=0.0, hardware_mass_kg=0.0)
    return frame, {"EI": E * W * H**3 / 12, "GJ": G * s["torsion_j"], "EA": E * W * H,
                   "EI_tube": E_TUBE * t["inertia"], "GJ_tube": G_TUBE * 2 * t["inertia"],
                   "EA_tube": E_TUBE * t["area"], "EI_arm": E * I_ARM}


def couple_twist(span: float, k: dict) -> float:
    """The drive figure without a tube: the couple T = 1 N m as +-F = T / (B + BF) on the tip
    section's aft- and fore-most nodes twists the beam by T span / GJ (net force 0), the arms
    bend as cantilevers (F a^3 / 3 EI); the figure is the least-squares rotation of the three
    tip section nodes (x = X0 + B, X0, X0 - BF), the definition of ``section_twist``."""
    f = 1.0 / (B + BF)
    phi = span / k["GJ"]
    x = np.array([B, 0.0, -BF])
    w = np.array([phi * B + f * B**3 / (3 * k["EI_arm"]), 0.0,
                  -(phi * BF + f * BF**3 / (3 * k["EI_arm"]))])
    r = x - x.mean()
    return float(w @ r / (r @ r))


@pytest.mark.parametrize("fixture", [RootFixture.FACE, RootFixture.RIB], ids=["face", "rib"])
def test_bench_cases_on_a_beam_without_tube(fixture):
    """Three-point bend E_f = E (with the beam's W, H; the lattice extents give E W H^3 / (w h^3));
    torsion tau = F b / atan(d / b) with d the tip's bending + twist x b + the arm's bending;
    drive (a couple on the tip section) from :func:`couple_twist`; axial EA / L. With the root
    rib clamped (``rib``) the cantilever cases see the span beyond it only; with ``face`` the
    rib is there but free."""
    frame, k = beam_frame(fixture=fixture)
    _, fig = bench_cases(frame)
    span = L - (RIB * L / N if fixture == RootFixture.RIB else 0.0)  # clamped length
    assert fig.flexural_modulus_pa == pytest.approx(E, rel=EXACT)
    assert fig.flexural_modulus_lattice_pa == pytest.approx(
        E * W * H**3 / (LATTICE_W * LATTICE_H**3), rel=EXACT)
    assert fig.bend_deflection_m == pytest.approx(L**3 / (48 * k["EI"]), rel=EXACT)
    assert fig.lever_m == pytest.approx(B, rel=1e-12)
    d = span**3 / (3 * k["EI"]) + B * B * span / k["GJ"] + B**3 / (3 * k["EI_arm"])
    assert fig.torsion_deflection_m == pytest.approx(d, rel=EXACT)
    assert fig.torsion_angle_rad == pytest.approx(math.atan(d / B), rel=EXACT)
    assert fig.spring_constant_nm_per_rad == pytest.approx(B / math.atan(d / B), rel=EXACT)
    twist = couple_twist(span, k)
    assert fig.drive_stiffness_nm_per_rad == pytest.approx(1.0 / twist, rel=EXACT)
    assert fig.tip_twist_per_torque_rad_per_nm == pytest.approx(twist, rel=EXACT)
    assert fig.lattice_axial_n_per_m == pytest.approx(k["EA"] / span, rel=EXACT)
    assert fig.wing_axial_n_per_m == pytest.approx(k["EA"] / span, rel=EXACT)
    assert fig.tube_axial_n_per_m is None


def test_bench_cases_on_a_beam_with_a_tube():
    """The tube in parallel with the beam, joined at the tip: it adds its EI and GJ to the
    torsion bench (held at the root), nothing to the drive stiffness (free to turn in its root
    bearing: the torque goes through the lattice alone), its EA to the wing's axial stiffness
    and nothing to the bend (it is not supported there)."""
    frame, k = beam_frame(tube=True)
    _, fig = bench_cases(frame)
    assert fig.flexural_modulus_pa == pytest.approx(E, rel=EXACT)
    d = L**3 / (3 * (k["EI"] + k["EI_tube"])) + B * B * L / (k["GJ"] + k["GJ_tube"]) \
        + B**3 / (3 * k["EI_arm"])
    assert fig.torsion_deflection_m == pytest.approx(d, rel=EXACT)
    assert fig.spring_constant_nm_per_rad == pytest.approx(B / math.atan(d / B), rel=EXACT)
    assert fig.drive_stiffness_nm_per_rad == pytest.approx(k["GJ"] / L, rel=EXACT)
    assert fig.lattice_axial_n_per_m == pytest.approx(k["EA"] / L, rel=EXACT)
    assert fig.wing_axial_n_per_m == pytest.approx((k["EA"] + k["EA_tube"]) / L, rel=EXACT)
    assert fig.tube_axial_n_per_m == pytest.approx(k["EA_tube"] / L, rel=EXACT)


@pytest.mark.parametrize("tube", [False, True], ids=["couple", "tube"])
def test_bench_cases_carry_their_models_loads_and_backend(tube, monkeypatch):
    """What the verify report draws from each case (its supported model, the load and its name
    for the title, the loaded nodes), the loads the figures are per, and the caller's solver
    backend in every solve."""
    import fabgen.analysis.connections as cases_module  # bench_cases solves through it

    seen = []

    def spy(model, cases, *, backend="auto", **kw):
        seen.append(backend)
        return solve_static(model, cases, backend=backend, **kw)

    monkeypatch.setattr(cases_module, "solve_static", spy)
    import fabgen.isolated

    monkeypatch.setattr(fabgen.isolated, "may_split", lambda: False)  # every solve seen here
    frame, _ = beam_frame(tube=tube)
    cases, fig = bench_cases(frame, backend="splu")
    assert seen == ["splu"] * 4
    assert fig.cases == tuple(cases)
    assert [c.name for c in cases] == ["bending", "torsion", "drive", "axial", "axial-lattice"]
    drive = "drive torque at the tip cap" if tube else "drive torque at the tip (couple)"
    assert [c.load.name for c in cases] == ["three-point bend", "torsion (trailing-edge force)",
                                           drive, "axial (wing)", "axial (lattice)"]
    loaded = [[N // 2], [N + 1], [N] if tube else [N + 3, N + 1], [N], [N]]
    assert [c.loaded_nodes.tolist() for c in cases] == loaded
    held = [bend_supports(frame), cantilever_supports(frame),
            cantilever_supports(frame, hold_tube=False), cantilever_supports(frame, hold_tube=False)]
    for c, sup in zip(cases, held):
        assert np.array_equal(c.model.supports, sup), c.name
    assert cases[4].model.n_nodes == frame.n_lattice_nodes
    assert fig.bend_force_n == fig.torsion_force_n == 1.0


def test_section_twist_of_a_rigid_motion():
    """A rigid rotation theta about a spanwise axis (trailing edge up) plus any translation,
    spanwise included, is read back as theta; a one-node 'section' gives its own -Ry."""
    rng = np.random.default_rng(7)
    nodes = rng.uniform(-0.1, 0.3, (9, 3))
    theta, centre = 0.013, np.array([0.07, 0.0, 0.01])
    disp = np.zeros((9, 6))
    r = nodes - centre
    disp[:, 0], disp[:, 2] = -theta * r[:, 2], theta * r[:, 0]  # Ry = -theta: x aft goes up
    disp[:, :3] += [2e-3, -5e-3, 4e-3]
    disp[:, 1] += 3e-3 * nodes[:, 2]  # and a spanwise warping that is no twist
    assert section_twist(nodes, disp) == pytest.approx(theta, rel=1e-12)
    one = np.zeros((1, 6))
    one[0, 4] = -0.02
    assert section_twist(nodes[:1], one) == pytest.approx(0.02, rel=1e-12)


# ------------------------------------------------------------------------- the golden figures


def golden_figures() -> dict:
    """The paper wing's outline-independent verify figures, as computed now (SI, g, Hz)."""
    from fabgen.analysis import verify_wing
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import load_spec

    r = verify_wing(wing_from_spec(load_spec(ROOT / "templates" / "dmw-2017.toml")),
                    modes=3, flight=False)
    b = r.bench
    return {
        "model": {"nodes": r.frame.model.n_nodes, "elements": r.frame.model.n_elements},
        "bending": {"flexural_modulus_pa": b.flexural_modulus_pa,
                    "flexural_modulus_lattice_pa": b.flexural_modulus_lattice_pa,
                    "deflection_m": b.bend_deflection_m},
        "torsion": {"spring_constant_nm_per_rad": b.spring_constant_nm_per_rad,
                    "deflection_m": b.torsion_deflection_m,
                    "drive_stiffness_nm_per_rad": b.drive_stiffness_nm_per_rad},
        "axial": {"lattice_n_per_m": b.lattice_axial_n_per_m,
                  "wing_n_per_m": b.wing_axial_n_per_m},
        "modes_without_parts_hz": [m.frequency_hz for m in r.modes],
        "mode_labels": [m.label for m in r.modes],
        "lengths_m": {"span_m": b.span_m, "width_m": b.width_m, "height_m": b.height_m,
                      "lattice_width_m": b.lattice_width_m,
                      "lattice_height_m": b.lattice_height_m, "lever_m": b.lever_m},
        "tube_axial_n_per_m": b.tube_axial_n_per_m,
        "mass_g": {"struts_g": r.struts_g, "struts_paper_convention_g": r.struts_paper_convention_g,
                   "caps_g": r.caps_g, "tube_g": r.tube_g, "skin_g": r.skin_g},
    }


#: tolerance per golden section (rel); see the module docstring
TOLERANCE = {"bending": SOLVED, "torsion": SOLVED, "axial": SOLVED,
             "modes_without_parts_hz": SOLVED, "lengths_m": SUMMED, "tube_axial_n_per_m": SUMMED,
             "mass_g": SUMMED}


def test_paper_wing_figures_match_the_golden_file():
    golden = json.loads(GOLDEN.read_text())["figures"]
    now = golden_figures()
    assert now.keys() == golden.keys()
    assert now["model"] == golden["model"]
    assert now["mode_labels"] == golden["mode_labels"]
    for section, rel in TOLERANCE.items():
        assert now[section] == pytest.approx(golden[section], rel=rel), section
    # the paper's own definition: E_f with the chord and the section's greatest thickness
    lengths = golden["lengths_m"]
    assert lengths["width_m"] == pytest.approx(0.3048, rel=SUMMED)  # 12 in chord
    assert lengths["height_m"] == pytest.approx(0.12 * 0.3048, rel=2e-3)  # NACA 0012


def write_golden() -> None:
    record = {
        "about": "fabgen verify figures of templates/dmw-2017.toml that depend on the lattice,"
                 " the spec and the solver, not on the part outlines; written by"
                 " `python tests/test_bench_pinned.py --write`, reviewed by hand"
                 " (tests/data/golden/README.md)",
        "units": "SI (m, N, Pa, Hz); masses in g",
        "figures": golden_figures(),
    }
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN.relative_to(ROOT)}: review the diff by hand before committing it")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_bench_pinned.py --write")
    write_golden()
