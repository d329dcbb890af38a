"""``sweep.csv`` and ``sweep.png`` (the paper's Fig. 21) from the rows of :func:`fabgen.sweep.run_sweep`."""

from __future__ import annotations

import csv
import io

COLUMNS = ("value", "cell_columns", "struts", "struts_g", "caps_g", "lattice_g", "flexural_modulus_pa", "spring_constant_nm_per_rad",
           "drive_stiffness_nm_per_rad", "specific_flexural_modulus_pa_per_kg",
           "specific_spring_constant_nm_per_rad_per_kg",
           "specific_drive_stiffness_nm_per_rad_per_kg", "first_frequency_hz", "first_mode",
           "skin_deflection_mm", "skin_navier_deflection_mm", "stress_ratio", "buckling_factor",
           "passed", "failed_requirements", "error")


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
               for k, v in r.items()}
        row[first] = row.pop("value")
        w.writerow(row)
    return buf.getvalue()


def plot_sweep(path, rows: list[dict], param: str, marker: float | None = None) -> None:
    """Fig. 21: absolute (left) and specific (right) bending and torsional stiffness."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in rows if not r.get("error")]  # failed points are in the CSV only
    x = [r["value"] for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=100)
    for ax, (ef, tau, drive, unit_e, unit_t, title) in zip(axes, (
            ("flexural_modulus_pa", "spring_constant_nm_per_rad", "drive_stiffness_nm_per_rad",
             "E_f [MPa]", "torsion [N m/rad]", "absolute"),
            ("specific_flexural_modulus_pa_per_kg", "specific_spring_constant_nm_per_rad_per_kg",
             "specific_drive_stiffness_nm_per_rad_per_kg", "E_f / mass [MPa/kg]",
             "torsion / mass [N m/rad/kg]", "specific (per strut mass)"))):
        ax.plot(x, [r[ef] / 1e6 for r in rows], "o-", color="#1f77b4", label="bending E_f")
        ax.set_ylabel(unit_e, color="#1f77b4")
        ax2 = ax.twinx()
        ax2.plot(x, [r[tau] for r in rows], "s--", color="#d62728",
                 label="torsion bench tau (tube held)")
        ax2.plot(x, [r[drive] for r in rows], "^:", color="#ff7f0e",
                 label="drive stiffness (lattice)")
        ax2.set_ylabel(unit_t, color="#d62728")
        lines = ax.get_lines() + ax2.get_lines()
        ax.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper left")
        if marker is not None:
            ax.axvline(marker, color="k", ls=":", lw=1)
        ax.set_xlabel(param)
        ax.set_title(title)
        ax.set_ylim(bottom=0)
        ax2.set_ylim(bottom=0)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


