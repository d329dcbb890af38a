"""The package's layers point one way: spec -> geometry -> parts -> stages; codecs below their users.

Every ``fabgen`` module is parsed (imports inside functions and ``TYPE_CHECKING`` blocks count
too) and each ``fabgen.*`` import is held against the rules below.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import fabgen

ENTRY = ("fabgen.cli", "fabgen.commands", "fabgen.pipeline", "fabgen.sweep")
STAGES = ("fabgen.stages",)
ANALYSIS = ("fabgen.analysis",)
CODEC_WRITERS = ("fabgen.io",)
#: the fabrication side: what verify gets only through fabgen.as_built.AsBuilt (issue 23)
FABRICATION = ("fabgen.parts", "fabgen.joints", "fabgen.model3d", "fabgen.as_built",
               "fabgen.part_mass", "fabgen.bom", "fabgen.skin", "fabgen.nest", "fabgen.stock",
               "fabgen.review")

#: (layer, what it must not import, why)
RULES: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("fabgen.solver", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS
     + ("fabgen.spec", "fabgen.parts", "fabgen.lattice", "fabgen.wing", "fabgen.airfoil", "fabgen.nest"),
     "the solver takes arrays and knows nothing of wings"),
    ("fabgen.lattice", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS
     + ("fabgen.spec", "fabgen.parts", "fabgen.wing", "fabgen.solver", "fabgen.nest"),
     "the lattice builder takes cells and grids, not specs"),
    ("fabgen.io", ENTRY + STAGES + ANALYSIS, "codecs never import stages or analysis"),
    ("fabgen.parts", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS, "parts never import writers"),
    ("fabgen.nest", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS, "nesting is geometry"),
    ("fabgen.airfoil", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS + ("fabgen.wing", "fabgen.parts"),
     "sections are data; the .dat codec hands them in"),
    ("fabgen.wing", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS + ("fabgen.parts",),
     "geometry takes data, not paths"),
    ("fabgen.analysis", ENTRY + STAGES + CODEC_WRITERS + FABRICATION,
     "the checks return values; stages write them; verify takes the wing and its AsBuilt"),
    ("fabgen.spec", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS
     + ("fabgen.parts", "fabgen.wing", "fabgen.solver", "fabgen.lattice"), "the spec is the root"),
    ("fabgen.stages", ENTRY, "stages are called by the pipeline, never the other way"),
    ("fabgen.joints", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS, "joint records are geometry"),
    ("fabgen.model3d", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS, "the 3-D fit is geometry"),
    ("fabgen.bom", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS, "the BOM counts; stages write it"),
    ("fabgen.stock", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS, "the stock check is geometry"),
    ("fabgen.limits", ENTRY + STAGES + ANALYSIS + CODEC_WRITERS, "limits read the spec only"),
    ("fabgen.skin", ENTRY + STAGES + ANALYSIS, "strips are geometry (the mesh value type aside)"),
    ("fabgen.review", ENTRY + STAGES + ANALYSIS, "the review reads files through the codecs"),
)


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def imported_modules(source: str, module: str) -> set[str]:
    """Every fabgen module ``source`` (the text of ``module``) imports, anywhere in the file."""
    package = module if module.endswith("__init__") else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative import
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                name = f"{base}.{node.module}" if node.module else base
            else:
                name = node.module or ""
            found.add(name)
            found.update(f"{name}.{a.name}" for a in node.names)  # "from fabgen import stages"
    return {n for n in found if _under(n, "fabgen")}


def violations(module: str, source: str) -> list[str]:
    """The layering rules ``module`` breaks, one line each."""
    out = []
    for layer, forbidden, why in RULES:
        if not _under(module, layer):
            continue
        for name in sorted(imported_modules(source, module)):
            for bad in forbidden:
                if _under(name, bad) and not _under(name, layer):
                    out.append(f"{module} imports {name}: {why}")
    return out


def package_modules() -> list[tuple[str, str]]:
    """(module name, source) of every module of the installed fabgen package."""
    root = Path(fabgen.__file__).parent
    mods = []
    for info in pkgutil.walk_packages([str(root)], prefix="fabgen."):
        spec = importlib.util.find_spec(info.name)
        mods.append((info.name, Path(spec.origin).read_text(encoding="utf-8")))
    return mods


def test_every_module_imports():
    for name, _ in package_modules():
        if name != "fabgen.__main__":  # runs the CLI on import
            importlib.import_module(name)


def test_layers_point_one_way():
    found = [v for name, src in package_modules() for v in violations(name, src)]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("module, line", [
    ("fabgen.solver.static", "from fabgen.spec import WingSpecFile"),
    ("fabgen.solver.static", "from fabgen import wing"),
    ("fabgen.lattice.build", "import fabgen.parts.catalog"),
    ("fabgen.io.dxf", "from fabgen.stages.output import Stage"),
    ("fabgen.io.frame3dd", "from fabgen.analysis import verify_wing"),
    ("fabgen.parts.outline", "    from fabgen.io.dxf import write_part_dxf"),
    ("fabgen.wing", "from fabgen.io.airfoil_dat import read_dat"),
    ("fabgen.parts.catalog", "from ..stages import output"),
])
def test_a_bad_import_added_on_purpose_is_caught(module, line):
    src = "def f():\n" + line if line.startswith(" ") else line
    assert violations(module, src), f"{line!r} in {module} was not caught"


def test_a_good_import_passes():
    assert not violations("fabgen.stages.waterjet", "from fabgen.io.dxf import write_part_dxf")
    assert not violations("fabgen.io.frame3dd", "from fabgen.solver.model import FrameModel")
