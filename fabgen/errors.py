"""The error hierarchy: one root, children that also inherit the builtin they refine.

Every error carries the process exit code the CLI uses for it: 2 for bad input (spec, files,
usage), 1 for a check that failed (unstable structure, geometry rule, requirement).
"""


class FabgenError(Exception):
    """Root of every error fabgen raises on purpose."""

    exit_code = 1
    label = "error"


class SpecError(FabgenError, ValueError):
    """A wing spec field is missing, unknown, of the wrong type or out of range."""

    exit_code = 2
    label = "spec error"


class InputFileError(FabgenError, ValueError):
    """An input file (airfoil .dat, Frame3DD .3dd, ...) cannot be read; names file and line."""

    exit_code = 2
    label = "input error"


class ModelError(FabgenError, ValueError):
    """A frame model is malformed: zero-length element, undefined node, non-positive section."""

    exit_code = 2
    label = "model error"


class UnstableStructureError(FabgenError, ArithmeticError):
    """The stiffness matrix is singular (mechanism or missing support) or the solve is inaccurate."""

    exit_code = 1
    label = "unstable structure"


class GeometryError(FabgenError, RuntimeError):
    """A part outline or feature broke a geometric rule (topology, radius, fit); names the part."""

    exit_code = 1
    label = "geometry error"


class CheckFailed(FabgenError, RuntimeError):
    """A requirement or design-rule check failed (the outputs are still written)."""

    exit_code = 1
    label = "check failed"


class OutputError(FabgenError, OSError):
    """The output place cannot be used: it holds files fabgen did not write, is a file or a link,
    is not writable, or the disk is full. Nothing of the user's is touched."""

    exit_code = 2
    label = "output error"


class ProblemTooLarge(FabgenError, ValueError):
    """The spec asks for a model beyond the stated size limits (cells, DOFs, memory)."""

    exit_code = 2
    label = "size error"


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: unwinds like Ctrl-C so staging folders are removed; ``signum`` set."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class FabgenWarning(UserWarning):
    """Something fabgen changed or assumed on the user's behalf (a coarse airfoil resampled);
    the CLI prints it as one ``fabgen: warning:`` line on stderr."""
