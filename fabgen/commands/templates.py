"""``fabgen templates [NAME] [--to DIR]``: list the bundled wing specs, or copy one to start from.

Without NAME: each template's name and what it is. With NAME: copy NAME.toml, and the airfoil
``.dat`` file it names, into DIR (default: the working folder); existing files are never
overwritten.
"""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    p = subparsers.add_parser("templates", help="list the bundled wing specs or copy one",
                              description=__doc__)
    p.add_argument("name", nargs="?", help="template to copy, e.g. dmw-2017")
    p.add_argument("--to", metavar="DIR", default=".", help="folder to copy into (default .)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from fabgen.errors import OutputError, SpecError
    from fabgen.templates import copy_template, template_summaries

    if args.name is None:
        rows = template_summaries()
        width = max(len(name) for name, _ in rows)
        for name, what in rows:
            print(f"{name:<{width}}  {what}")
        return 0
    names = [n for n, _ in template_summaries()]
    if args.name not in names:
        raise SpecError(f"template {args.name!r}: no such template (bundled: {', '.join(names)})")
    try:
        written = copy_template(args.name, Path(args.to))
    except FileExistsError as exc:
        raise OutputError(f"{exc.filename}: exists; fabgen does not overwrite it") from None
    for path in written:
        print(path)
    return 0
