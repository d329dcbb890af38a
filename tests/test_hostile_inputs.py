"""Issue 28: hostile inputs end in one line, bounded: sweeps that stop, a review bounded by its
input and not by the drawing, generated hostile drawings. Split from test_output_rules.py so
the two run side by side."""

from __future__ import annotations

from pathlib import Path

import pytest

from fabgen.cli import main

STUB = ('name = "stub"\n[wing]\nhalf_span_cells = 2\n[requirements]\n'
        'target_twist_deg = 0.2\nservo_torque_nm = 100\n')


def _err(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    return lines[-1] if lines else ""


# 5. sweeps stop


def test_a_sweep_is_limited_and_stops_on_sigterm(tmp_path, capsys):
    import signal
    import subprocess
    import sys
    import time

    spec = tmp_path / "stub.toml"
    spec.write_text(STUB)
    values = [str(0.3 + 0.001 * k) for k in range(201)]
    assert main(["sweep", str(spec), "--param", "structure.node_radius_mm", "--values",
                 *values]) == 2
    assert "at most 200 without --allow-large" in _err(capsys)
    proc = subprocess.Popen(
        [sys.executable, "-m", "fabgen", "sweep", str(spec), "--param", "structure.node_radius_mm",
         "--values", *values[:40], "--jobs", "2", "--progress", "-o", str(tmp_path / "sw")],
        cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    line = ""
    while "sweep points" not in line and time.monotonic() < deadline:  # a point is done
        line = proc.stderr.readline()
        if not line and proc.poll() is not None:
            break
    proc.send_signal(signal.SIGTERM)
    start = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - start < 30  # not the 38 points left (about a minute)
    assert proc.returncode == 128 + signal.SIGTERM and "Traceback" not in err
    if (tmp_path / "sw").exists():  # the points done before the signal are written
        import csv

        rows = list(csv.DictReader((tmp_path / "sw" / "sweep.csv").read_text().splitlines()))
        assert len(rows) == 40 and any(r["error"] == "interrupted before it ran" for r in rows)
        assert any(r["error"] != "interrupted before it ran" for r in rows)
        assert "points done before the interrupt" in err


# 6. the review is bounded by its input, not by the drawing


def _dxf(path: Path, fill) -> Path:
    import ezdxf

    doc = ezdxf.new("R2000")
    fill(doc, doc.modelspace())
    doc.saveas(path)
    return path


@pytest.mark.parametrize("name, fill, says", [
    ("nan", lambda d, m: m.add_line((0, 0), (float("nan"), 1), dxfattribs={"layer": "CUT_OUTER"}),
     "not a finite number"),
    ("huge", lambda d, m: m.add_circle((0, 0), 1e9, dxfattribs={"layer": "CUT_OUTER"}),
     "reaches 1e+09 from the origin"),
    ("bulge", lambda d, m: m.add_lwpolyline([(0, 0, 0, 0, 1e12), (1, 0, 0, 0, 0)],
                                            format="xyseb", close=True,
                                            dxfattribs={"layer": "CUT_OUTER"}),
     "from the origin"),
])
def test_a_small_file_describing_a_huge_drawing_is_one_line(tmp_path, name, fill, says, capsys):
    """A few bytes asked for gigabytes to exabytes of samples (the OOM killer once ended it)."""
    path = _dxf(tmp_path / f"{name}.dxf", fill)
    assert main(["review", str(path)]) == 2
    assert says in _err(capsys)


def test_nested_blocks_and_many_lines_end(tmp_path):
    """Ten INSERTs of a block ten deep (10^11 lines once exploded) and 3 000 loose LINEs
    (chained by a scan of every piece per step, quadratic) end: a hang guard, not a timing."""
    import subprocess
    import sys

    def nested(doc, msp):
        prev = None
        for k in range(12):
            block = doc.blocks.new(f"B{k}")
            if prev is None:
                block.add_line((0, 0), (1, 1), dxfattribs={"layer": "CUT_OUTER"})
            else:
                for j in range(10):
                    block.add_blockref(prev, (j, 0))
            prev = f"B{k}"
        msp.add_blockref(prev, (0, 0))

    def lines(doc, msp):
        import numpy as np

        rng = np.random.default_rng(1)
        for x, y in rng.uniform(0, 1000, (3000, 2)):
            msp.add_line((x, y), (x + 1, y + 0.5), dxfattribs={"layer": "CUT_OUTER"})

    for fill in (nested, lines):
        path = _dxf(tmp_path / f"{fill.__name__}.dxf", fill)
        proc = subprocess.run([sys.executable, "-m", "fabgen", "review", str(path)],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode in (1, 2) and "Traceback" not in proc.stderr


# 7. hostile drawings, generated


def test_hostile_drawings_end_in_one_line(tmp_path):
    """Random LINE / CIRCLE / ARC / LWPOLYLINE records with extreme and non-finite numbers:
    the review ends 0, 1 or 2, never with a traceback (in-process, so any exception fails)."""
    hypothesis = pytest.importorskip("hypothesis")
    from hypothesis import HealthCheck, example, given, settings
    from hypothesis import strategies as st

    number = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                       st.floats(-1e3, 1e3), st.sampled_from([0.0, 1e-12, 1e300, -1e300]))
    entity = st.tuples(st.sampled_from(["line", "circle", "arc", "poly", "text"]),
                       st.lists(number, min_size=6, max_size=6))
    drawings = st.lists(entity, min_size=1, max_size=8)
    count = [0]

    @settings(max_examples=40, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))  # the same drawings every run
    @given(drawings)
    @example([("line", [0.0, 1.0, 1.0, 0.0, 0.0, 0.0])] * 2)  # found: two pieces, one "ring"
    def check(ents):
        import ezdxf

        count[0] += 1
        doc = ezdxf.new("R2000")
        m = doc.modelspace()
        at = {"layer": "CUT_OUTER"}
        try:
            for kind, v in ents:
                if kind == "line":
                    m.add_line((v[0], v[1]), (v[2], v[3]), dxfattribs=at)
                elif kind == "circle":
                    m.add_circle((v[0], v[1]), v[2], dxfattribs=at)
                elif kind == "arc":
                    m.add_arc((v[0], v[1]), v[2], v[3], v[4], dxfattribs=at)
                elif kind == "poly":
                    m.add_lwpolyline([(v[0], v[1], 0, 0, v[4]), (v[2], v[3], 0, 0, v[5])],
                                     format="xyseb", close=True, dxfattribs=at)
                else:
                    m.add_text("x" * int(abs(v[0]) % 5000 if v[0] == v[0] and abs(v[0]) < 1e6
                                         else 3), dxfattribs=at)
            path = tmp_path / f"h{count[0]}.dxf"
            doc.saveas(path)
        except (ValueError, TypeError, OverflowError):
            return  # ezdxf would not write it: not a file anyone can hand fabgen
        assert main(["review", str(path)]) in (0, 1, 2)

    check()
    assert hypothesis is not None and count[0] > 0
