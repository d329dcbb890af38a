"""``fabgen completion SHELL``: print a completion script for bash, zsh or fish.

The script is written from fabgen's own parser, so it always knows this version's commands and
options; ``--param`` completes the spec's dotted fields, ``--backend`` its choices, and every
other argument completes file names. Install it once::

    fabgen completion bash > ~/.local/share/bash-completion/completions/fabgen
    eval "$(fabgen completion zsh)"                                  # in ~/.zshrc
    fabgen completion fish > ~/.config/fish/completions/fabgen.fish
"""

from __future__ import annotations

import argparse
import sys

SHELLS = ("bash", "zsh", "fish")


def register(subparsers) -> None:
    p = subparsers.add_parser("completion", help="print a shell completion script (bash, zsh,"
                              " fish)", description=__doc__)
    p.add_argument("shell", choices=SHELLS, help="the shell to complete in")
    p.set_defaults(func=run)


def command_options(parser: argparse.ArgumentParser) -> dict[str, dict[str, tuple[str, ...]]]:
    """{command: {option string: its choices (empty: a file or a free value; a flag has
    ``None``)}} from the parser."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = {}
    for name, p in sub.choices.items():
        opts = {}
        for a in p._actions:
            for o in a.option_strings:
                if a.nargs == 0:
                    opts[o] = None
                else:
                    opts[o] = tuple(str(c) for c in a.choices) if a.choices else ()
        out[name] = opts
    return out


def spec_fields() -> tuple[str, ...]:
    """Every dotted spec field a ``--param`` can name."""
    from fabgen.spec import field_table

    return tuple(row[0] for row in field_table() if "[]" not in row[0])


def script(shell: str, parser: argparse.ArgumentParser) -> str:
    """The completion script for ``shell``."""
    opts = command_options(parser)
    fields = " ".join(spec_fields())
    commands = " ".join(opts)
    if shell == "fish":
        lines = ["# fabgen completion for fish (fabgen completion fish)",
                 "complete -c fabgen -f -n __fish_use_subcommand -l version -d 'print the version'"]
        for name in opts:
            lines.append(f"complete -c fabgen -f -n __fish_use_subcommand -a {name}")
            for o, choices in opts[name].items():
                if not o.startswith("--"):
                    continue
                cond = f"-n '__fish_seen_subcommand_from {name}'"
                if o == "--param":
                    lines.append(f"complete -c fabgen {cond} -l param -x -a '{fields}'")
                elif choices:
                    lines.append(f"complete -c fabgen {cond} -l {o[2:]} -x -a '{' '.join(choices)}'")
                elif choices is None:
                    lines.append(f"complete -c fabgen {cond} -l {o[2:]}")
                else:
                    lines.append(f"complete -c fabgen {cond} -l {o[2:]} -r -F")
            if name == "completion":
                lines.append(f"complete -c fabgen -n '__fish_seen_subcommand_from completion'"
                             f" -x -a '{' '.join(SHELLS)}'")
        return "\n".join(lines) + "\n"
    cases = []
    for name, o in opts.items():
        words = " ".join(o) + (" " + " ".join(SHELLS) if name == "completion" else "")
        cases.append(f"        {name}) opts=\"{words}\" ;;")
    choice_cases = []
    for name, o in opts.items():
        for opt, choices in o.items():
            if choices:
                choice_cases.append(f"        {name}:{opt}) COMPREPLY=($(compgen -W"
                                    f" \"{' '.join(choices)}\" -- \"$cur\")); return ;;")
    body = "\n".join([
        "# fabgen completion for bash and zsh (fabgen completion bash|zsh)",
        *(["autoload -U +X bashcompinit && bashcompinit"] if shell == "zsh" else []),
        "_fabgen() {",
        "    local cur prev cmd opts",
        "    cur=\"${COMP_WORDS[COMP_CWORD]}\"",
        "    prev=\"${COMP_WORDS[COMP_CWORD-1]}\"",
        "    cmd=\"${COMP_WORDS[1]}\"",
        "    if [ \"$COMP_CWORD\" -eq 1 ]; then",
        f"        COMPREPLY=($(compgen -W \"{commands} --help --version\" -- \"$cur\")); return",
        "    fi",
        "    case \"$prev\" in",
        f"        --param) COMPREPLY=($(compgen -W \"{fields}\" -- \"$cur\")); return ;;",
        "    esac",
        "    case \"$cmd:$prev\" in",
        *choice_cases,
        "    esac",
        "    case \"$cmd\" in",
        *cases,
        "        *) opts=\"\" ;;",
        "    esac",
        "    if [[ \"$cur\" == -* || \"$cmd\" == completion ]]; then",
        "        COMPREPLY=($(compgen -W \"$opts\" -- \"$cur\"))",
        "    else",
        "        COMPREPLY=($(compgen -f -- \"$cur\"))",
        "    fi",
        "}",
        "complete -o filenames -o bashdefault -F _fabgen fabgen",
    ])
    return body + "\n"


def run(args: argparse.Namespace) -> int:
    from fabgen.cli import build_parser

    sys.stdout.write(script(args.shell, build_parser()))
    return 0
