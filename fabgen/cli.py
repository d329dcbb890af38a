"""The ``fabgen`` command line: a thin argparse front over the pipeline.

Subcommands live in :mod:`fabgen.commands`, one small module each with ``register(subparsers)``;
they import numpy, shapely, ezdxf and the solver inside their run functions so that
``fabgen --version`` stays instant.

Exit codes: 0 ok, 1 a check failed (stiffness, mass, design rule, unstable structure),
2 bad spec, bad input file or bad usage. The user sees a one-line message, not a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import signal
import sys

from fabgen import __version__
from fabgen.errors import FabgenError, Terminated

COMMAND_MODULES = ("generate", "verify", "sweep", "design", "solve", "templates", "init",
                   "review", "completion")

#: examples shown at the end of each command's --help
EXAMPLES = {
    "generate": ("fabgen generate templates/dmw-2017.toml",
                 "fabgen generate my-wing.toml -o out/try-1 --no-pictures"),
    "verify": ("fabgen verify my-wing.toml",
               "fabgen verify my-wing.toml --json - --no-pictures | python -m json.tool"),
    "sweep": ("fabgen sweep my-wing.toml --param lattice.pitch_mm --values 30:40:2",
              "fabgen sweep my-wing.toml --param structure.strut_width_mm"
              " --param structure.sheet_thickness_mm --values 1.3 1.524"),
    "design": ("fabgen design templates/dmw-2017.toml",
               "fabgen design my-wing.toml -o out/try-1 --no-package"),
    "solve": ("fabgen solve model.3dd --out model.out",
              "fabgen solve -i model.3dd -o model.out      (Frame3DD's own flags)",
              "fabgen solve model.3dd --json - --modes 6"),
    "review": ("fabgen review out/dmw-2017",
               "fabgen review part_mm.dxf --rules my-wing.toml --json -"),
    "templates": ("fabgen templates", "fabgen templates dmw-2017 --to ."),
    "init": ("fabgen init my-wing.toml --name my-wing",),
    "completion": ("fabgen completion bash > ~/.local/share/bash-completion/completions/fabgen",
                   'eval "$(fabgen completion zsh)"      (in ~/.zshrc)',
                   "fabgen completion fish > ~/.config/fish/completions/fabgen.fish"),
}

#: each command's exit codes (every command: 130 on Ctrl-C, 128 + N on signal N)
EXIT_CODES = {
    "generate": ("0  the package is written and every check passed",
                 "1  the package is written, but a check failed: a requirement or the physics,"
                 " the fit check, the assembly order or a design rule (see review/index.html)",
                 "2  bad spec, bad input file, bad usage, or an output place fabgen may not use"),
    "verify": ("0  every requirement and physics check passed",
               "1  a requirement or physics check failed, or the structure is unstable",
               "2  bad spec, bad input file, bad usage or output place"),
    "sweep": ("0  every point ran and passed",
              "1  a point failed a check or could not be built (its row in sweep.csv says why)",
              "2  bad usage: a field not in the spec, a bad value or range, a bad scheduler"),
    "design": ("0  a design meets every requirement and its package passes generate",
               "1  no design meets every requirement (the binding requirement and the closest"
               " design are named), or the winner's package fails a check",
               "2  bad spec, bad usage, or an output place fabgen may not use"),
    "solve": ("0  solved", "1  the structure is unstable (a mechanism or no supports)",
              "2  bad input file (or .csv input, not supported), bad usage or output place"),
    "review": ("0  no design-rule errors (warnings may be printed)",
               "1  a design rule is broken", "2  a file that is not a DXF fabgen can read"),
    "templates": ("0  listed or copied", "2  an unknown template, or a file already there"),
    "init": ("0  written", "2  the file is already there, or bad usage"),
    "completion": ("0  the script printed", "2  an unknown shell"),
}


def _epilog(name: str) -> str:
    """The examples and exit codes at the end of a command's --help."""
    import textwrap

    codes = [*EXIT_CODES.get(name, ()), "130 Ctrl-C; 128 + N signal N (an output folder is left"
                                        " as it was, or written in full)"]
    lines = ["examples:", *(f"  {e}" for e in EXAMPLES.get(name, ())), "", "exit codes:",
             *(textwrap.fill(c, width=88, initial_indent="  ", subsequent_indent="       ")
               for c in codes)]
    return "\n".join(lines)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole CLI; ``only``: the one command to register (its module alone is imported: what
    :func:`main` does when the first word names a command), or all of them when it is absent."""
    parser = argparse.ArgumentParser(
        prog="fabgen",
        description="Discretely assembled CFRP lattice wings: cut files, BOM, 3D model, frame check.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="start here:\n  fabgen templates                         the bundled specs\n"
               "  fabgen generate templates/dmw-2017.toml  the whole package into out/dmw-2017/\n"
               "  fabgen init my-wing.toml                 a commented spec of your own\n"
               "\n'fabgen COMMAND --help' gives each command's options, examples and exit codes.",
    )
    parser.add_argument("--version", action="version", version=f"fabgen {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES if only is None else (only,):
        try:
            module = importlib.import_module(f"fabgen.commands.{name}")
        except ModuleNotFoundError as exc:  # a command still being built is simply absent
            if exc.name != f"fabgen.commands.{name}":
                raise
            continue
        module.register(subparsers)
    if only is not None and not subparsers.choices:  # a command still being built: as without only
        return build_parser()
    for name, sub in subparsers.choices.items():
        sub.description = plain_text(sub.description)
        sub.formatter_class = argparse.RawDescriptionHelpFormatter
        sub.epilog = _epilog(name)
        out = sub.add_argument_group("progress")
        out.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
        out.add_argument("-v", "--verbose", action="store_true", help="progress with detail")
        out.add_argument("--progress", action="store_true",
                         help="progress lines even when stderr is not a terminal")
    return parser


def plain_text(doc: str | None) -> str | None:
    """A docstring as help text: reST markup (``code``, :func:`name`) shown plainly."""
    if doc is None:
        return None
    import re

    doc = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", doc)
    return doc.replace("``", "'")


def _show_fabgen_warnings() -> None:
    """Every :class:`~fabgen.errors.FabgenWarning` as one ``fabgen: warning:`` line."""
    import warnings

    from fabgen.errors import FabgenWarning

    shown = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, FabgenWarning):
            print(f"fabgen: warning: {message}", file=sys.stderr)
        else:
            shown(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    warnings.simplefilter("always", FabgenWarning)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the process exit code."""
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=words[0] if words and words[0] in COMMAND_MODULES else None)
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if words and not words[0].startswith("-") and words[0] not in commands.choices:
        import difflib

        near = difflib.get_close_matches(words[0], list(commands.choices), n=1, cutoff=0.5)
        near = near or [c for c in commands.choices if c.startswith(words[0])][:1]
        hint = f"; did you mean {near[0]}?" if near else ""
        print(f"fabgen: unknown command {words[0]!r}{hint} (commands:"
              f" {', '.join(commands.choices)})", file=sys.stderr)
        return 2
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on bad usage and 0 on --help/--version
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    from fabgen.progress import Progress

    args.say = Progress(quiet=getattr(args, "quiet", False), verbose=getattr(args, "verbose", False),
                        force=getattr(args, "progress", False))
    from fabgen import signals

    signals.committed.clear()  # this command's outputs only
    _show_fabgen_warnings()
    try:
        with _terminate_as_interrupt():
            return int(args.func(args) or 0)
    except FabgenError as exc:
        print(f"{exc.label}: {exc}", file=sys.stderr)
        return exc.exit_code
    except Terminated as exc:
        print(f"fabgen: stopped by {signal.Signals(exc.signum).name}; {_what_was_replaced()}",
              file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print(f"fabgen: interrupted; {_what_was_replaced()}", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `fabgen ... | head`: the reader left; end quietly
        _silence_stdout()
        return 141  # 128 + SIGPIPE, as a shell reports a pipe's writer
    except OSError as exc:  # a full standard output (> /dev/full), a disk gone: one line
        _silence_stdout()
        where = exc.filename or "standard output"
        print(f"fabgen: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2


def _what_was_replaced() -> str:
    """What a stopped command leaves: nothing replaced, or the outputs it finished before."""
    from fabgen import signals

    if not signals.committed:
        return "nothing was replaced"
    return ("after " + ", ".join(signals.committed) + " had been written in full (the new"
            " output is complete)")


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush of a closed pipe does
    not print "Exception ignored ... BrokenPipeError" on the way out."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


@contextlib.contextmanager
def _terminate_as_interrupt():
    """While a command runs, SIGTERM and SIGHUP unwind like Ctrl-C (staging folders removed)."""

    from fabgen import signals

    def raise_terminated(signum, frame):
        signals.received.append(signum)  # kept even if this exception is swallowed
        if not signals.holding:  # else raised where the held-back step ends
            raise Terminated(signum)

    def quiet_unraisable(info, _default=sys.unraisablehook):
        # a Terminated swallowed in a __del__ or a finaliser is already recorded and raised
        # again at the next checkpoint: no "Exception ignored" traceback for it
        if not isinstance(info.exc_value, Terminated):
            _default(info)

    wanted = [s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None]
    try:
        previous = {s: signal.signal(s, raise_terminated) for s in wanted}
    except ValueError:  # not the main thread (a test runner's worker): leave signals alone
        yield
        return
    hook, sys.unraisablehook = sys.unraisablehook, quiet_unraisable
    try:
        yield
    finally:
        sys.unraisablehook = hook
        for s, handler in previous.items():
            signal.signal(s, handler)


if __name__ == "__main__":
    sys.exit(main())
