"""``fabgen init [SPEC]``: write a commented starter spec (default ``wing.toml``).

Every field is listed with its meaning, unit, default and allowed range, commented out except
the few a wing needs; ``fabgen generate SPEC`` runs on it as written. An existing file is never
overwritten.
"""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    p = subparsers.add_parser("init", help="write a commented starter spec", description=__doc__)
    p.add_argument("spec", nargs="?", default="wing.toml", help="file to write (default wing.toml)")
    p.add_argument("--name", default="my-wing", help="the wing's name (default my-wing)")
    p.set_defaults(func=run)


def starter_spec_text(name: str) -> str:
    """The commented starter spec: every field of :func:`fabgen.spec.field_table`."""
    from fabgen.spec import field_table

    # the paper's wing less its requirements: it flies and twists 10 deg within its allowables
    import json

    # a TOML basic string (JSON's escapes are TOML's): a quote in the name cannot break it
    active = {"name": json.dumps(name, ensure_ascii=False), "wing.half_span_cells": "22",
              "torque_tube.wall_thickness_mm": "2.0", "torque_tube.youngs_modulus_pa": "120e9"}
    lines = ["# A fabgen wing spec. Lines starting with '#' are comments; uncomment a field to set",
             "# it. Units are in the field names' comments; lengths in mm. `fabgen generate` this",
             "# file to get the cut files, the 3-D model and the checks.", ""]
    derived = _starter_derived(active)
    section = None
    for field, unit, default, allowed, doc in field_table():
        if "[]" in field:
            continue
        head, _, key = field.rpartition(".")
        if head != section:
            section = head
            lines += ["", f"[{head}]"] if head else []
        if field == "lattice.regions":
            lines += ["# [[lattice.regions]]  a second cell type in chosen cells, e.g.",
                      '# cell = "kelvin"', "# chord_cells = [0, 2]", "# span_cells = [4, 8]"]
            continue
        notes = "; ".join(x for x in (f"[{unit}]" if unit else "", allowed) if x)
        lines.append(f"# {doc}" + (f" ({notes})" if notes else ""))
        value = "" if default == "null" else default
        if field in active:
            lines.append(f"{key} = {active[field]}")
        elif value:
            lines.append(f"# {key} = {value}")
        else:  # not set: derived, or off; an example that is valid when uncommented
            example, why = unset_example(field, derived)
            lines.append(f"# {key} = {example}   # not set by default: {why}")
    return "\n".join(lines) + "\n"


def unset_example(field: str, derived: dict) -> tuple[str, str]:
    """(a TOML value that the starter spec takes for ``field``, why it is not set): the value
    the starter derives where it derives one, else a sensible example."""
    import json

    fixed = {"airfoil.dat_file": ('"my-airfoil.dat"', "a Selig or Lednicer .dat file beside this"
                                  " spec, used instead of naca (comment naca out)"),
             "structure.rib_cap_width_mm": ("1.6", "the narrowest band the outline keeps")}
    if field in fixed:
        return fixed[field]
    if field == "wing.half_span_mm":
        return (f"{derived['wing']['half_span_mm']:.1f}", "instead of half_span_cells (comment"
                " that out); this starter's half span")
    spec = derived["_spec"]
    if field == "skin.pin_leg_spacing_mm":
        from fabgen.skin import default_leg_spacing_mm

        return (f"{default_leg_spacing_mm(spec):.3f}", "the rib, the pin and the tolerances"
                " (this starter's value)")
    if field == "torque_tube.collar_bolt_circle_mm":
        tt = spec.torque_tube
        return (f"{tt.outer_diameter_mm + 4 * tt.collar_bolt_hole_mm:g}", "the tube's diameter"
                " + 4 bolt holes (this starter's value)")
    section, _, key = field.partition(".")
    value = derived.get(section, {}).get(key)
    why = "derived from the other fields (this starter's value)"
    if value is None and section == "joints" and key.startswith("snap_"):
        from fabgen import joints

        value = getattr(joints, key)(spec)  # the snap-fit's own sizing
        why = "sized from the sheet and the machine (this starter's value)"
        if value is None and key == "snap_arm_length_mm":
            return "12.0", "the longest each crossing's cell holds, no longer than it must be"
    if value is None and section == "design":  # the design's width bounds
        from fabgen.design.run import min_buildable_width_mm

        value = (min_buildable_width_mm(spec) if key == "min_strut_width_mm"
                 else spec.structure.strut_width_mm)
        why = ("the narrowest strut the machine builds (this starter's value)"
               if key == "min_strut_width_mm" else "the strut width (this starter's value)")
    if value is None and section in ("requirements", "lumped_mass"):
        value = _paper_wing().get(section, {}).get(key)
        why = "no limit; the paper wing's (templates/dmw-2017.toml)"
    if value is None:
        return ("1.0" if section == "lumped_mass" else "0.0"), "off"
    if isinstance(value, str):
        return json.dumps(value), why
    return f"{float(f'{value:.4g}')!r}", why


def _paper_wing() -> dict:
    import tomllib

    from fabgen.templates import TEMPLATE_DIR

    return tomllib.loads((TEMPLATE_DIR / "dmw-2017.toml").read_text(encoding="utf-8"))


def _starter_derived(active: dict) -> dict:
    """The values the starter spec derives (spec.json's), for the fields it leaves unset."""
    import tomllib

    from fabgen.spec import parse_spec, spec_used

    text = "\n".join(f"{k} = {v}" for k, v in active.items() if "." not in k)
    tables: dict = {}
    for k, v in active.items():
        if "." in k:
            head, _, key = k.rpartition(".")
            tables.setdefault(head, []).append(f"{key} = {v}")
    text += "".join(f"\n[{h}]\n" + "\n".join(rows) for h, rows in tables.items()) + "\n"
    spec = parse_spec(tomllib.loads(text))
    return {**spec_used(spec), "_spec": spec}


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from fabgen.errors import OutputError
    from fabgen.spec import parse_spec

    path = Path(args.spec)
    text = starter_spec_text(args.name)
    import tomllib

    parse_spec(tomllib.loads(text), base_dir=path.parent)  # the starter is itself a valid spec
    try:
        with open(path, "x", encoding="utf-8", newline="\n") as f:
            f.write(text)
    except FileExistsError:
        raise OutputError(f"{path}: exists; fabgen does not overwrite it") from None
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({exc.strerror})") from None
    print(f"wrote {path}: fabgen generate {path}")
    return 0
