"""The streaming DXF reader (fabgen.io.dxf_fast) that the generate's review reads its own files
with: every record equal to ezdxf's on every file the templates write, and every file it
cannot read as ezdxf does left to ezdxf."""

import numpy as np
import pytest

from fabgen.io.dxf_entities import read_entities
from fabgen.io.dxf_fast import read_fast

FIELDS = ("index", "layer", "dxftype", "color", "closed", "circle", "line", "arc", "text",
          "where")


def _same(a, b) -> None:
    assert (a.dxfversion, a.insunits, a.layer_colors, a.audit_errors) == \
        (b.dxfversion, b.insunits, b.layer_colors, b.audit_errors)
    assert len(a.entities) == len(b.entities)
    for x, y in zip(a.entities, b.entities):
        assert [getattr(x, f) for f in FIELDS] == [getattr(y, f) for f in FIELDS]
        assert np.array_equal(x.xyb, y.xyb)


@pytest.mark.parametrize("name", ["dmw-2017", "dat-naca4415"])
def test_every_written_file_reads_as_ezdxf_reads_it(generated, name):
    out = generated(name).output_dir
    files = sorted(out.rglob("*.dxf"))
    assert len(files) > 10
    for path in files:
        fast = read_fast(path)
        assert fast is not None, path
        _same(read_entities(path), fast)


def _minimal(entities: str, *, handle_model: str = "1F") -> str:
    return ("  0\nSECTION\n  2\nHEADER\n  9\n$ACADVER\n  1\nAC1015\n  9\n$INSUNITS\n 70\n4\n"
            "  0\nENDSEC\n  0\nSECTION\n  2\nTABLES\n  0\nTABLE\n  2\nLAYER\n  0\nLAYER\n"
            "  5\n10\n  2\n0\n 62\n7\n  0\nLAYER\n  5\n11\n  2\nCUT_OUTER\n 62\n7\n  0\nENDTAB\n"
            f"  0\nTABLE\n  2\nBLOCK_RECORD\n  0\nBLOCK_RECORD\n  5\n{handle_model}\n"
            "  2\n*Model_Space\n  0\nENDTAB\n  0\nENDSEC\n"
            f"  0\nSECTION\n  2\nENTITIES\n{entities}  0\nENDSEC\n  0\nEOF\n")


SQUARE = ("  0\nLWPOLYLINE\n  5\n{h}\n330\n1F\n100\nAcDbEntity\n  8\nCUT_OUTER\n 62\n7\n"
          "100\nAcDbPolyline\n 90\n4\n 70\n1\n 10\n0.0\n 20\n0.0\n 42\n0.5\n 10\n10.0\n"
          " 20\n0.0\n 10\n10.0\n 20\n10.0\n 10\n0.0\n 20\n10.0\n")


def test_a_plain_file_reads_as_ezdxf_reads_it(tmp_path):
    path = tmp_path / "square_mm.dxf"
    path.write_text(_minimal(SQUARE.format(h="30")))
    fast = read_fast(path)
    assert fast is not None and fast.entities[0].xyb[0, 2] == 0.5
    _same(read_entities(path), fast)


def test_what_it_cannot_read_as_ezdxf_does_is_left_to_ezdxf(tmp_path):
    mtext = ("  0\nMTEXT\n  5\n31\n330\n1F\n100\nAcDbEntity\n  8\n0\n100\nAcDbMText\n"
             " 10\n1.0\n 20\n2.0\n 30\n0.0\n 40\n2.5\n  1\nA{\\fArial;B}\n")
    cases = {
        "mtext": _minimal(mtext),  # escapes and a type it does not read
        "crlf": _minimal(SQUARE.format(h="30")).replace("\n", "\r\n"),
        "escape": _minimal(SQUARE.format(h="30")).replace("CUT_OUTER", "CUT\\U+00C4"),
        "paper": _minimal(SQUARE.format(h="30").replace("  8\nCUT_OUTER\n",
                                                        " 67\n1\n  8\nCUT_OUTER\n")),
    }
    for name, text in cases.items():
        path = tmp_path / f"{name}_mm.dxf"
        path.write_bytes(text.encode("ascii"))
        assert read_fast(path) is None, name
        read_entities(path, fast=True)  # ezdxf reads it (or names why not), as without fast


def test_structural_faults_are_counted(tmp_path):
    twice = SQUARE.format(h="30") + SQUARE.format(h="30")  # one handle on two entities
    path = tmp_path / "twice_mm.dxf"
    path.write_text(_minimal(twice))
    assert read_fast(path).audit_errors == 1
    stray = SQUARE.format(h="30").replace("330\n1F\n", "330\n2A\n")  # not the model space's
    path.write_text(_minimal(stray))
    assert read_fast(path).audit_errors == 1
