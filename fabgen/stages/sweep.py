"""``sweep.csv`` and ``sweep.png`` (the paper's Fig. 21) from the rows of :func:`fabgen.sweep.run_sweep`."""

from __future__ import annotations

import csv
import io

COLUMNS = ("value", "cell_columns", "struts", "struts_g", "caps_g", "lattice_g", "flexural_modulus_pa", "spring_constant_nm_per_rad",
           "drive_stiffness_nm_per_rad", "specific_flexural_modulus_pa_per_kg",
           "specific_spring_constant_nm_per_rad_per_kg",
           "specific_drive_stiffness_nm_per_rad_per_kg", "first_frequency_hz", "first_mode",
           "skin_deflection_mm", "skin_navier_deflection_mm", "stress_ratio", "buckling_factor",
           "actuator_margin", "passed", "failed_requirements", "error")


def rows_csv(rows: list[dict], params: tuple[str, ...] | list[str] = ("value",)) -> str:
    """The rows as CSV; the first column is headed by the swept spec field(s), whose names carry
    their unit (e.g. ``lattice.pitch_mm``; several joined by ``+``)."""
    from fabgen.stages.output import spreadsheet_safe

    buf = io.StringIO()
    first = "+".join(params)
    w = csv.DictWriter(buf, fieldnames=(first, *COLUMNS[1:]), lineterminator="\n", restval="")
    w.writeheader()
    for r in rows:
        row = {k: spreadsheet_safe(f"{v:.6g}" if isinstance(v, float) else v)
               for k, v in r.items() if k != "checks"}
        row[first] = row.pop("value")
        w.writerow(row)
    return buf.getvalue()


def plot_sweep(path, rows: list[dict], param: str, marker: float | None = None) -> None:
    """Fig. 21: absolute (left) and specific (right) bending and torsional stiffness; below, one
    panel per checked criterion (every requirement and physics check a point ran): its value
    over the sweep against its limit, a failing point marked with a red cross. A point that
    could not be built or failed to run is a grey band where it falls among the others, and is
    listed under the figure with its reason (as in sweep.csv)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ran = [r for r in rows if not r.get("error")]  # failed points are in the CSV, and bands here
    x = [r["value"] for r in ran]
    broken = [r["value"] for r in rows if r.get("error") and x and min(x) <= r["value"] <= max(x)]
    criteria = _criteria(ran)
    n_rows = 1 + (len(criteria) + 2) // 3
    fig = plt.figure(figsize=(12, 4.2 + 2.6 * (n_rows - 1)), dpi=100)
    grid = fig.add_gridspec(n_rows, 6, height_ratios=[1.6] + [1.0] * (n_rows - 1))
    axes = [fig.add_subplot(grid[0, :3]), fig.add_subplot(grid[0, 3:])]
    for ax, (ef, tau, drive, unit_e, unit_t, title) in zip(axes, (
            ("flexural_modulus_pa", "spring_constant_nm_per_rad", "drive_stiffness_nm_per_rad",
             "E_f [MPa]", "torsion [N m/rad]", "absolute"),
            ("specific_flexural_modulus_pa_per_kg", "specific_spring_constant_nm_per_rad_per_kg",
             "specific_drive_stiffness_nm_per_rad_per_kg", "E_f / mass [MPa/kg]",
             "torsion / mass [N m/rad/kg]", "specific (per strut mass)"))):
        ax.plot(x, [r[ef] / 1e6 for r in ran], "o-", color="#1f77b4", label="bending E_f")
        ax.set_ylabel(unit_e, color="#1f77b4")
        ax2 = ax.twinx()
        ax2.plot(x, [r[tau] for r in ran], "s--", color="#d62728",
                 label="torsion bench tau (tube held)")
        ax2.plot(x, [r[drive] for r in ran], "^:", color="#ff7f0e",
                 label="drive stiffness (lattice)")
        ax2.set_ylabel(unit_t, color="#d62728")
        lines = ax.get_lines() + ax2.get_lines()
        ax.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper left")
        _decorate(ax, marker, broken)
        ax.set_xlabel(param)
        ax.set_title(title)
        ax.set_ylim(bottom=0)
        ax2.set_ylim(bottom=0)
    for k, (name, (unit, kind, points)) in enumerate(criteria.items()):
        ax = fig.add_subplot(grid[1 + k // 3, 2 * (k % 3):2 * (k % 3) + 2])
        xs = [p[0] for p in points]
        ax.plot(xs, [p[1] for p in points], "o-", color="#1f77b4", ms=4, label="value")
        ax.plot(xs, [p[2] for p in points], "-", color="k", lw=1.2,
                label=f"limit ({'at most' if kind == 'max' else 'at least'})")
        bad = [p for p in points if p[3] is False]
        if bad:
            ax.plot([p[0] for p in bad], [p[1] for p in bad], "x", color="#d62728", ms=9,
                    mew=2, label="fails")
        _decorate(ax, marker, broken)
        ax.set_title(f"{name} [{unit}]", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.legend(fontsize=7, loc="best")
    failed = [f"{r['value']:g}: {r['error']}"[:110] for r in rows if r.get("error")]
    if failed:
        fig.text(0.01, 0.003, "not run: " + "; ".join(failed[:4])
                 + (f"; and {len(failed) - 4} more (sweep.csv)" if len(failed) > 4 else ""),
                 fontsize=8, color="#555555", va="bottom")
    fig.tight_layout(rect=(0, 0.02 if failed else 0, 1, 1))
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


def _criteria(rows: list[dict]) -> dict:
    """{criterion name: (unit, kind, [(value of the swept field, value, limit, passed)])} over
    the rows that ran, in the order the checks first appear."""
    out: dict = {}
    for r in rows:
        for name, value, limit, kind, unit, passed in r.get("checks", ()):
            out.setdefault(name, (unit, kind, []))[2].append((r["value"], value, limit, passed))
    return out


def _decorate(ax, marker: float | None, broken: list[float]) -> None:
    """The spec's own value as a dotted line; the points that did not run as grey bands."""
    if marker is not None:
        ax.axvline(marker, color="k", ls=":", lw=1)
    for b in broken:
        ax.axvline(b, color="#bbbbbb", lw=6, alpha=0.6, zorder=0)
