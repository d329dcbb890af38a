"""Tolerance stacks: every fit the parts make, at the extremes of the stock and the cut.

The DXF files hold nominal geometry. A waterjet holds a feature's size to about
``machine.cut_tolerance_mm`` (+-0.13 mm local, FABRICATION.md), a CFRP plate its thickness to
``structure.sheet_thickness_tolerance_mm`` (+-0.127 mm), a laser a film hole to
``skin.laser_tolerance_mm``. Each :class:`Stack` is one fit as a clearance [mm]: nominal, least
and most over those extremes (worst case, not statistical), and whether the least still lets
the parts go together (``binds``: below zero they must be forced).

* **slot**: a plate of t +- dt in a slot of t + c +- tau: c - dt - tau to c + dt + tau.
* **crossing loop**: sheet, rib foot, seat, stringer foot, sheet: the two halves' seat-to-foot
  heights are each cut to +- tau, so a loop closed at nominal would bind by up to 2 tau (one
  half standing that far off its feet); the seat is cut open by 2 tau
  (``JointSizes.seat_gap``), so the loop's clearance runs from 0 to 4 tau and both halves
  always stand on their feet. A stringer cell (``joints.stringer_cells``) butts on its rib: its
  seat is its hold across the sheet there and stays closed; one contact of its loop opens by
  up to 2 tau, which the cell's tie takes up.
* **pin legs**: a two-leg pin's legs straddle the rib: spacing - pin diameter - the rib, less
  the film holes' tolerance.
* **detent**: the rib's detent nub (t +- dt thick, its width cut to +- tau) in the strip's hole
  (drawn ``skin.laser_tolerance_mm`` + the sheet tolerance larger all round), a side.
* **snap-fit**: :func:`fabgen.joints.snap_worst_case`'s least engagement.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True, kw_only=True)
class Stack:
    """One fit's clearance [mm] at nominal and at the worst extremes; ``binds``: the least is
    below zero (an interference) where the fit must go together freely; ``note``: how to read
    it."""

    name: str
    nominal_mm: float
    least_mm: float
    most_mm: float
    must_clear: bool
    note: str

    @property
    def binds(self) -> bool:
        return self.must_clear and self.least_mm < -1e-9

    def line(self) -> str:
        flag = " BINDS" if self.binds else ""
        return (f"{self.name} {self.nominal_mm:+.2f} mm ({self.least_mm:+.2f} to"
                f" {self.most_mm:+.2f}){flag}")


def detent_clearance_mm(spec) -> float:
    """What the strip's detent hole is drawn larger than the nub, each way [mm]: the laser's
    tolerance and the sheet's (the nub is the rib's thickness)."""
    return spec.skin.laser_tolerance_mm + spec.structure.sheet_thickness_tolerance_mm


def tolerance_stacks(spec) -> tuple[Stack, ...]:
    """Every fit of the parts as a clearance at the tolerance extremes (module docstring)."""
    from fabgen.joints import seat_gap_mm, snap_worst_case
    from fabgen.skin import default_leg_spacing_mm

    m, st, sk = spec.machine, spec.structure, spec.skin
    tau, dt, lt = m.cut_tolerance_mm, st.sheet_thickness_tolerance_mm, sk.laser_tolerance_mm
    t, c = st.sheet_thickness_mm, m.slot_clearance_mm
    out = [Stack(name="slot", nominal_mm=c, least_mm=c - dt - tau, most_mm=c + dt + tau,
                 must_clear=True, note="machine.slot_clearance_mm against the sheet and cut"
                                       " tolerances")]
    if spec.joints.stringer_cells:  # a cell's seat is its datum: not cut open
        out.append(Stack(name="crossing loop", nominal_mm=0.0, least_mm=-2 * tau,
                         most_mm=2 * tau, must_clear=False,
                         note="sheet, rib foot, seat, cell foot: a stringer cell's seat is its"
                              " hold across the sheet, not cut open; one contact opens by up to"
                              " 2 x machine.cut_tolerance_mm, which the cell's tie takes up"))
    else:
        gap = seat_gap_mm(spec)
        out.append(Stack(name="crossing loop", nominal_mm=gap, least_mm=gap - 2 * tau,
                         most_mm=gap + 2 * tau, must_clear=True,
                         note="sheet, rib foot, seat, stringer foot: the seat is cut open by"
                              " 2 x machine.cut_tolerance_mm, so the loop never binds"))
    legs = sk.pin_leg_spacing_mm if sk.pin_leg_spacing_mm is not None \
        else default_leg_spacing_mm(spec)
    gap = legs - sk.pin_diameter_mm - t
    out.append(Stack(name="pin legs", nominal_mm=gap, least_mm=gap - dt - lt,
                     most_mm=gap + dt + lt, must_clear=True,
                     note="skin.pin_leg_spacing_mm over the rib and the pin, against the sheet"
                          " and laser tolerances"))
    d = detent_clearance_mm(spec)
    spread = (lt + max(dt, tau)) / 2  # a side: the hole's size and the nub's thickness / width
    out.append(Stack(name="detent", nominal_mm=d, least_mm=d - spread, most_mm=d + spread,
                     must_clear=True, note="the strip's detent hole round the rib's nub, a"
                                           " side"))
    worst = snap_worst_case(spec)
    out.append(Stack(name="snap-fit engagement", nominal_mm=worst.engagement_nominal_mm,
                     least_mm=worst.engagement_min_mm,
                     most_mm=worst.deflection_max_mm, must_clear=False,
                     note="the barb under the tongue; at or below 0 it may not latch (the"
                          " ties hold the cells)"))
    return tuple(out)


def stacks_summary(spec) -> str:
    """One line: every stack's clearance, nominal (least to most)."""
    return "; ".join(s.line() for s in tolerance_stacks(spec))


#: the spec field that sets each fit that must clear, and what it must be at least
_FIELDS = {"slot": "machine.slot_clearance_mm", "pin legs": "skin.pin_leg_spacing_mm",
           "detent": "skin.laser_tolerance_mm", "crossing loop": "machine.cut_tolerance_mm"}


def check_stacks(spec) -> None:
    """Refuse a spec whose parts would bind at the tolerance extremes, naming the field and
    the value that clears."""
    from fabgen.errors import SpecError

    for s in tolerance_stacks(spec):
        if s.binds:
            field = _FIELDS[s.name]
            section, key = field.split(".")
            value = getattr(getattr(spec, section), key)
            shown = "default" if value is None else f"{value:g}"
            raise SpecError(f"{field} = {shown}: the {s.name} fit binds at the tolerance"
                            f" extremes ({s.least_mm:+.3f} mm: {s.note}); must give at least"
                            f" {-s.least_mm:.3g} mm more")
