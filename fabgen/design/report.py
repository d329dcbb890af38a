"""What ``fabgen design`` writes: the winning spec as TOML (commented: what changed and why),
``design.json`` and ``design.md`` (every iterate, the active constraints, the runners-up) and
``tradeoff.png`` (the paper's Fig. 21: stiffness and specific stiffness against the strut
width, the winner marked). Plain functions of a :class:`fabgen.design.run.DesignRun`."""

from __future__ import annotations

import math

import numpy as np

from fabgen import __version__

#: a requirement within this fraction of its limit at the optimum is active (it binds)
ACTIVE_SLACK = 0.03

_FIGURES = (("lattice_g", "lattice mass", "g", 1.0),
            ("flexural_modulus_pa", "flexural modulus E_f", "MPa", 1e-6),
            ("spring_constant_nm_per_rad", "torsional spring constant", "N m/rad", 1.0),
            ("drive_stiffness_nm_per_rad", "drive stiffness at the tube", "N m/rad", 1.0),
            ("actuator_torque_nm", "actuator torque at the target twist", "N m", 1.0),
            ("first_frequency_hz", "first natural frequency", "Hz", 1.0),
            ("buckling_factor", "buckling factor", "-", 1.0),
            ("max_stress_ratio", "stress ratio (x FoS)", "-", 1.0))


def slack(value: float | None, limit: float | None, kind: str) -> float | None:
    """How far a requirement is from its limit, relative (>= 0: met)."""
    if value is None or limit is None or limit == 0:
        return None
    return value / limit - 1.0 if kind == "min" else 1.0 - value / limit


def active_constraints(it) -> list[tuple[str, float]]:
    """(name, slack) of the requirements that bind at the iterate ``it``, tightest first."""
    out = [(name, s) for name, (v, lim, kind) in it.constraints.items()
           if (s := slack(v, lim, kind)) is not None and s < ACTIVE_SLACK]
    return sorted(out, key=lambda t: t[1])


def _iterate_json(it) -> dict:
    r = lambda x: None if x is None or (isinstance(x, float) and not math.isfinite(x)) \
        else float(f"{x:.6g}")  # noqa: E731
    return {"choice": it.choice, "outer": it.outer, "widths_mm": list(it.widths_mm),
            "feasible": it.feasible, "objective": r(it.objective),
            **{k: r(getattr(it, k)) for k, *_ in _FIGURES},
            "failed": list(it.failed), **({"error": it.error} if it.error else {}),
            **({"predicted": {k: r(v) for k, v in it.predicted.items()}} if it.predicted else {})}


def design_record(run, spec) -> dict:
    """The ``design.json`` record (SI; masses g)."""
    winner = run.winner
    out = {"name": spec.name, "fabgen": __version__, "objective": run.objective,
           "units": "SI (m, N, Pa, s); masses in g, widths in mm",
           "interrupted": run.interrupted,
           "baseline": _iterate_json(run.baseline),
           "choices": [{"label": c.label, "variables": [
               {"name": n, "lower_mm": lo, "upper_mm": hi}
               for n, (lo, hi) in zip(c.variable_names, c.bounds_mm)],
               "error": c.error or None,
               "iterates": [_iterate_json(it) for it in c.iterates]} for c in run.choices],
           "winner": None, "runners_up": []}
    if winner is not None:
        choice, it = winner
        out["winner"] = {"choice": choice.label, **_iterate_json(it),
                         "active_constraints": [{"name": n, "slack": float(f"{s:.4g}")}
                                                for n, s in active_constraints(it)]}
        out["runners_up"] = [{"choice": c.label, **_iterate_json(i)} for c, i in run.ranked[1:]]
    return out


def _fmt(v, scale: float) -> str:
    return "-" if v is None else f"{v * scale:.4g}"


def design_markdown(run, spec, *, package_passed: bool | None, package_note: str = "") -> str:
    """``design.md``: the winner beside the spec as written, why, the history."""
    base = run.baseline
    win = run.winner
    lines = [f"# fabgen design: {spec.name}", "",
             f"Objective: **{_objective_words(run.objective)}**, subject to every requirement"
             " of the spec and the physics checks (strength and buckling with the factor of"
             " safety, the actuator margin), each candidate checked as the parts make it.", ""]
    if run.interrupted:
        lines += ["Interrupted: the best design found before the interrupt.", ""]
    if win is None:
        close = run.closest()
        lines += ["**No design met every requirement.**", ""]
        if close is not None:
            c, it = close
            lines += [f"Closest: {c.label}, widths {list(it.widths_mm)} mm, failing"
                      f" {', '.join(it.failed)}.", ""]
    else:
        c, it = win
        lines += ["| figure | as specified | design | change |", "|---|---:|---:|---:|"]
        for key, label, unit, scale in _FIGURES:
            a, b = getattr(base, key), getattr(it, key)
            ch = "" if a in (None, 0) or b is None else f"{(b / a - 1) * 100:+.1f} %"
            lines.append(f"| {label} [{unit}] | {_fmt(a, scale)} | {_fmt(b, scale)} | {ch} |")
        lines += ["", f"Choice: {c.label}.", "", "Widths [mm]:", ""]
        lines += ["| variable | lower | upper | design |", "|---|---:|---:|---:|"]
        for name, (lo, hi), w in zip(c.variable_names, c.bounds_mm, it.widths_mm):
            lines.append(f"| {name} | {lo:g} | {hi:g} | {w:g} |")
        act = active_constraints(it)
        lines += ["", "Active constraints at the optimum (within"
                  f" {ACTIVE_SLACK:.0%} of the limit): "
                  + (", ".join(f"{n} ({s:+.1%})" for n, s in act) or "none") + ".", ""]
        if package_passed is not None:
            lines += [f"The winning spec built by `fabgen generate` on its own (`package/`):"
                      + (" passed (exit 0), its verify.json the figures above to 1e-6"
                         if package_passed else " FAILED")
                      + (f" ({package_note})" if package_note else "") + ".", ""]
        if len(run.ranked) > 1:
            lines += ["Runners-up:", "", "| choice | objective | lattice g | E_f MPa |",
                      "|---|---:|---:|---:|"]
            for cc, ii in run.ranked[1:]:
                lines.append(f"| {cc.label} | {ii.objective:.4g} | {ii.lattice_g:.4g} |"
                             f" {ii.flexural_modulus_pa * 1e-6:.4g} |")
            lines.append("")
    lines += ["## History", "", "Every checked design, in order (objective: "
              f"{_objective_words(run.objective)}):", "",
              "| choice | # | feasible | objective | lattice g | E_f MPa | torsion N m/rad |"
              " drive N m/rad | buckling | fails |", "|---|---:|---|---:|---:|---:|---:|---:|---:|---|"]
    for c in run.choices:
        for it in c.iterates:
            lines.append(f"| {c.label} | {it.outer} | {'yes' if it.feasible else 'no'} |"
                         f" {_fmt(it.objective, 1)} | {_fmt(it.lattice_g, 1)} |"
                         f" {_fmt(it.flexural_modulus_pa, 1e-6)} |"
                         f" {_fmt(it.spring_constant_nm_per_rad, 1)} |"
                         f" {_fmt(it.drive_stiffness_nm_per_rad, 1)} |"
                         f" {_fmt(it.buckling_factor, 1)} |"
                         f" {(it.error or ', '.join(it.failed))[:90]} |")
    return "\n".join(lines) + "\n"


def _objective_words(objective: str) -> str:
    return {"mass": "least lattice mass",
            "actuator_torque": "least actuator torque at the target twist",
            "twist_per_torque": "most twist per N m at the tube"}[objective]


# ----------------------------------------------------------------------------------------------
# the winning spec


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)  # Python's repr of an int or a finite float is TOML
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML for {type(v).__name__}")


def spec_toml(data: dict, *, header: list[str], notes: dict[str, str]) -> str:
    """The spec's TOML data as TOML text; ``notes`` maps dotted keys to an end-of-line
    comment, ``header`` lines open the file as comments."""
    lines = [f"# {h}" if h else "#" for h in header] + [""]
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict)}
    for k, v in scalars.items():
        lines.append(_line(k, v, notes.get(k)))
    for table, body in data.items():
        if not isinstance(body, dict):
            continue
        lines += ["", f"[{table}]"]
        arrays = {}
        for k, v in body.items():
            if isinstance(v, list) and v and isinstance(v[0], dict):
                arrays[k] = v
                continue
            if isinstance(v, dict):
                continue  # no spec table nests a table
            lines.append(_line(k, v, notes.get(f"{table}.{k}")))
        for k, rows in arrays.items():
            if f"{table}.{k}" in notes:
                lines += ["", f"# {notes[f'{table}.{k}']}"]
            for row in rows:
                lines += ["", f"[[{table}.{k}]]"] + [_line(rk, rv, None) for rk, rv in row.items()]
    return "\n".join(lines) + "\n"


def _line(key: str, value, note: str | None) -> str:
    text = f"{key} = {_toml_value(value)}"
    return f"{text}  # {note}" if note else text


def winning_spec_text(run, spec, variable_why: dict[str, str]) -> str:
    """The winner's spec as TOML, its changes commented."""
    choice, it = run.winner
    data = it.spec_data
    base = run.baseline.spec_data
    notes = {}
    for table, body in data.items():
        if not isinstance(body, dict):
            continue
        for k, v in body.items():
            was = base.get(table, {}).get(k) if isinstance(base.get(table), dict) else None
            if k == "strut_regions":
                continue
            if was != v:
                notes[f"{table}.{k}"] = f"design: was {_toml_value(was) if was is not None else 'unset'}"
    act = ", ".join(n for n, _ in active_constraints(it)) or "no requirement"
    notes["structure.strut_regions"] = (
        "design: a width per region (was one width everywhere); each region's width is"
        " listed with why in design.md")
    header = [f"fabgen design {__version__}: the winning design for {spec.name}",
              f"objective: {_objective_words(run.objective)}; choice: {choice.label}",
              f"as specified: {run.baseline.objective:.4g}, this design: {it.objective:.4g}"
              if run.baseline.objective is not None else f"this design: {it.objective:.4g}",
              f"active at the optimum: {act}", ""]
    header += [f"{name}: {w:g} mm ({variable_why.get(name, '')})"
               for name, w in zip(choice.variable_names, it.widths_mm)]
    return spec_toml(data, header=header, notes=notes)


def variable_reasons(choice, it) -> dict[str, str]:
    """Why each width is where it is: at a bound, or held by the active constraints."""
    act = ", ".join(n for n, _ in active_constraints(it)) or "the objective"
    out = {}
    for name, (lo, hi), w in zip(choice.variable_names, choice.bounds_mm, it.widths_mm):
        if w <= lo + 1e-9:
            out[name] = "at the narrowest strut the machine builds"
        elif w >= hi - 1e-9:
            out[name] = "at its upper bound"
        else:
            out[name] = f"held by {act}"
    return out


def mean_strut_width_mm(choice, it) -> float:
    """The mean of an iterate's strut widths (the cap's left out) [mm]."""
    w = [x for name, x in zip(choice.variable_names, it.widths_mm) if name != "stringer caps"]
    return float(np.mean(w)) if w else float("nan")


def plot_tradeoff(path, run) -> None:
    """``tradeoff.png``: E_f and E_f per gram against the mean strut width of every checked
    design, a colour per discrete choice (filled: it meets every requirement; hollow: it
    does not), the spec as written and the winner marked: the paper's Fig. 21, over the
    design's own variables."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
    base = run.baseline
    base_w = base.spec_data.get("structure", {}).get("strut_width_mm") if base.spec_data else None
    for ax, specific in zip(axes, (False, True)):
        def y(it):
            return it.flexural_modulus_pa * 1e-6 / (it.lattice_g if specific else 1.0)

        for k, c in enumerate(run.choices):
            pts = [it for it in c.iterates if it.lattice_g is not None]
            if not pts:
                continue
            colour = f"C{k % 10}"
            for it in pts:
                ax.plot(mean_strut_width_mm(c, it), y(it), "o", ms=5, color=colour,
                        mfc=colour if it.feasible else "none")
            ax.plot([], [], "o", color=colour, label=c.label)
        if base.lattice_g is not None and base_w is not None:
            ax.plot(base_w, y(base), "s", ms=9, mfc="none", mew=2, color="k", label="as specified")
        if run.winner is not None:
            c, it = run.winner
            ax.plot(mean_strut_width_mm(c, it), y(it), "*", ms=15, color="C3",
                    mec="k", label="design")
        ax.set_xlabel("mean strut width [mm]")
        ax.set_ylabel("E_f per lattice gram [MPa/g]" if specific else "flexural modulus E_f [MPa]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    axes[0].set_title("stiffness (filled: meets every requirement)", fontsize=9)
    axes[1].set_title("specific stiffness", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
