"""What each joint resists: the load path of every joint kind, as data.

A joint joins two parts at one place. Pull one part away from the other along each global
axis, or turn it about one, and something resists, or nothing does. :data:`LOAD_PATHS` says
what, for each kind of connection the frame model makes (:mod:`fabgen.as_built` picks the kind
from the joint records, :mod:`fabgen.analysis.connections` turns it into springs and solves
the one-sided ones). Axes are the wing's (x chordwise, y spanwise, z up): every part lies in an
axis plane (a rib in x-z, a stringer in y-z, the spar sheet in x-y).

Each entry is for the *second* part (``b``) relative to the first (``a``, the part that keeps
the lattice node: the rib at a crossing, the spar sheet at a foot):

* ``RIGID``: held both ways (slot walls, an interlock);
* ``FREE``: nothing resists (a butt turns freely about its face; a foot stands on a face);
* ``CONTACT``: one-sided: ``b`` cannot move into ``a`` (compression is carried), it lifts off
  freely (tension is not);
* ``CONTACT_TIE``: one-sided contact, and when it lifts a spring holds it (a cable tie's band,
  a snap-fit barb under its latch), of the stiffness :mod:`fabgen.as_built` states;
* ``TIE``: a spring that holds ``b`` only as it leaves ``a`` (a snap-fit barb under its latch
  where the seat is cut open); ``b`` moves into ``a`` freely.

For the one-sided entries ``separates`` names the direction in which ``b`` leaves ``a``:
``"toward_mid_plane"`` (a stringer leaving its rib's seat: down for an upper half),
``"away_from_mid_plane"`` (a half lifting off the spar sheet: up for an upper half),
``"away_from_rib"`` (a stringer cell leaving the rib face it butts on).

The crossings' rotations are held where the slots interlock over the pad's depth (a continuous
stringer half); a stringer cell meets its rib on a butt face the sheet's thickness wide, which
carries no moment. A crossing's seat is cut open (``JointSizes.seat_gap``, twice the cut
tolerance) where the stringer runs on through the rib, so that both halves stand on their
feet whatever the cut: the seat carries nothing up or down (its gap is far more than the
joints' elastic motion), a snap-fit's barb holds the stringer as it leaves the rib. A stringer
cell's seat is its datum and stays closed. Feet are pinned: a half stands on the sheet's face; the tie (or, for an
untied foot, the rib crossings around it and friction) holds it in the sheet's plane: shear is
taken as held, which is an assumption of this model, stated in ``verify.md``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Law(enum.IntEnum):
    """How one relative motion of two joined parts is resisted (the value is stored in arrays)."""

    RIGID = 0
    FREE = 1
    CONTACT = 2
    CONTACT_TIE = 3
    TIE = 4


#: the laws solved one-sided (each pass opens or closes them by the sign of the motion)
ONE_SIDED = (Law.CONTACT, Law.CONTACT_TIE, Law.TIE)
#: the laws with a spring of their own (as built: a tie's band, a snap-fit's arm)
SPRUNG = (Law.CONTACT_TIE, Law.TIE)


#: names of the one-sided directions, their codes in the arrays
SEPARATES = ("", "toward_mid_plane", "away_from_mid_plane", "away_from_rib")

DOF_AXES = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True, slots=True, kw_only=True)
class Resist:
    """One relative DOF of a connection: its law, how the parts make it, and for a one-sided
    law the direction in which the second part leaves the first."""

    law: Law
    how: str
    separates: str = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class LoadPath:
    """What a kind of connection resists, per global DOF (Dx, Dy, Dz, Rx, Ry, Rz)."""

    name: str
    parts: str  # "a -> b"
    dofs: tuple[Resist, Resist, Resist, Resist, Resist, Resist]

    def to_json(self) -> dict:
        return {"name": self.name, "parts": self.parts,
                "dofs": {ax: {"law": r.law.name.lower(), "how": r.how,
                              **({"separates": r.separates} if r.separates else {})}
                         for ax, r in zip(DOF_AXES, self.dofs)}}


_HELD_ROT = Resist(law=Law.RIGID, how="the interlocked slots hold the plates square over the"
                                      " pad's depth")
_FREE_ROT = Resist(law=Law.FREE, how="a butt on a face the sheet's thickness wide carries no"
                                     " moment")
_PIN_ROT = Resist(law=Law.FREE, how="a foot stands on the sheet's face: no moment continuity")

INTERLOCKED_CROSSING = LoadPath(
    name="interlocked_crossing", parts="rib half -> stringer half (continuous through the rib)",
    dofs=(Resist(law=Law.RIGID, how="the rib's slot walls hold the stringer"),
          Resist(law=Law.RIGID, how="the stringer's slot walls hold the rib"),
          Resist(law=Law.FREE, how="the seat is cut open by twice the cut tolerance: the"
                                   " slot roots never bear (both halves stand on their feet)"),
          _HELD_ROT, _HELD_ROT, _HELD_ROT))

BUTT_CROSSING = LoadPath(
    name="butt_crossing", parts="rib half -> stringer cell (cut at the rib plane)",
    dofs=(Resist(law=Law.RIGID, how="the cell's half pad sits in the rib's slot"),
          Resist(law=Law.CONTACT, how="the cell's cap and pad end butt on the rib's face: they"
                                      " push, they never pull", separates="away_from_rib"),
          Resist(law=Law.CONTACT, how="the rib's slot root bears on the cell's half pad (a"
                                      " cell's seat is not cut open: its datum)",
                 separates="toward_mid_plane"),
          _FREE_ROT, _FREE_ROT, _FREE_ROT))

SNAPPED = Resist(law=Law.TIE, how="the snap-fit barb under the stringer's tongue as it leaves"
                                  " the rib (the arm's axial stiffness); towards the rib the"
                                  " seat's gap: free", separates="toward_mid_plane")
SNAPPED_BUTT = Resist(law=Law.CONTACT_TIE, how="a cell's seat in compression; the snap-fit barb"
                                               " under its tongue in tension (the arm's axial"
                                               " stiffness)", separates="toward_mid_plane")

FOOT = LoadPath(
    name="foot_on_sheet", parts="spar sheet -> rib or stringer half",
    dofs=(Resist(law=Law.RIGID, how="held in the sheet's plane (the tie's clamp, the crossings"
                                    " around it): assumed"),
          Resist(law=Law.RIGID, how="held in the sheet's plane (the tie's clamp, the crossings"
                                    " around it): assumed"),
          Resist(law=Law.CONTACT, how="the foot stands on the sheet's face",
                 separates="away_from_mid_plane"),
          _PIN_ROT, _PIN_ROT, _PIN_ROT))

TIED = Resist(law=Law.RIGID, how="the foot on the sheet in compression; the cable tie, pulled"
                                 " tight, in tension (its load is checked against its rating)")

UNSEATED = LoadPath(
    name="unseated_crossing", parts="rib half -> stringer (the fit check finds them apart)",
    dofs=tuple(Resist(law=Law.FREE, how="the slots do not seat: nothing touches")
               for _ in range(6)))

UNRECORDED = LoadPath(
    name="unrecorded", parts="two parts at one node with no joint record between them",
    dofs=tuple(Resist(law=Law.RIGID, how="no joint record: held as a rigid node (counted in the"
                                         " report)") for _ in range(6)))

TIP_TAB = LoadPath(
    name="tip_tab", parts="spar sheet -> tip cap plate (a stringer's two tabs through its slot)",
    dofs=(Resist(law=Law.RIGID, how="the tabs bear on the slot's walls across; the halves they"
                                    " end are tied to the sheet at this, their last, foot"),
          Resist(law=Law.RIGID, how="pushed in, the plate bears on the sheet's end face; pulled"
                                    " off, on the band of the tie through both tabs, pulled"
                                    " tight (as a tied foot)"),
          Resist(law=Law.RIGID, how="the tabs' ends bear on the slot's ends (half the slot"
                                    " clearance of play each way, not modelled)"),
          Resist(law=Law.FREE, how="two tabs in one slot with clearance: no moment continuity"),
          Resist(law=Law.FREE, how="two tabs in one slot with clearance: no moment continuity"),
          Resist(law=Law.FREE, how="two tabs in one slot with clearance: no moment continuity")))

#: every kind of connection, by name (the index is stored in arrays)
LOAD_PATHS = (INTERLOCKED_CROSSING, BUTT_CROSSING, FOOT, UNSEATED, UNRECORDED, TIP_TAB)


def path_index(path: LoadPath) -> int:
    return LOAD_PATHS.index(path)


def with_dof(path: LoadPath, axis: int, resist: Resist) -> tuple[Resist, ...]:
    """``path``'s entries with the one at ``axis`` (0..5) replaced (a snap-fit, a tie)."""
    return tuple(resist if i == axis else r for i, r in enumerate(path.dofs))
