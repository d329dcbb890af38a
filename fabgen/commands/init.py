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
        else:
            lines.append(f"# {key} =   (not set)")
    return "\n".join(lines) + "\n"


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
