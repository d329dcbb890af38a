"""``fabgen design``'s run: every discrete choice optimised (in parallel), the winner chosen.

Workers get plain data only (the spec's TOML data, its folder, the ``[design]`` settings as a
dict), so local processes and a Dask cluster run the same function, :func:`design_choice`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fabgen.design.optimise import violation


#: the widest stringer cap the design tries, over its widest strut
CAP_GROWTH = 2.0


@dataclass(frozen=True, slots=True, kw_only=True)
class ChoiceResult:
    """One discrete choice's search: its variables (names, bounds), every iterate, the best."""

    label: str
    data: dict  # the choice's spec data (before the widths)
    variable_names: tuple[str, ...]
    bounds_mm: tuple[tuple[float, float], ...]
    iterates: tuple  # fabgen.design.optimise.Iterate
    error: str = ""  # the choice cannot be built at all

    @property
    def best(self):
        ok = [it for it in self.iterates if it.feasible]
        return min(ok, key=lambda it: it.objective) if ok else None


@dataclass(frozen=True, slots=True, kw_only=True)
class DesignRun:
    """Every choice's result and the winner (None: nothing feasible)."""

    objective: str
    baseline: object  # the spec as written, checked: an Iterate
    choices: tuple[ChoiceResult, ...]
    interrupted: bool = False

    @property
    def ranked(self) -> list[tuple[ChoiceResult, object]]:
        """(choice, its best iterate) of the feasible choices, best first."""
        out = [(c, c.best) for c in self.choices if c.best is not None]
        return sorted(out, key=lambda t: t[1].objective)

    @property
    def winner(self):
        r = self.ranked
        return r[0] if r else None

    def closest(self):
        """The iterate that misses its requirements by the least (for an infeasible design):
        (choice, iterate), or None when nothing could be built."""
        built = [(c, it) for c in self.choices for it in c.iterates if not it.error]
        if not built:
            return None
        return min(built, key=lambda t: (len(t[1].failed), violation(t[1])))


def choice_variables(data: dict, base_dir: str, settings: dict):
    """The width variables of one choice's wing (:func:`fabgen.design.variables.width_variables`)."""
    from fabgen.design.variables import width_variables
    from fabgen.pipeline import wing_from_spec
    from fabgen.spec import parse_spec
    from fabgen.wing import narrowest_kept_mm

    spec = parse_spec(data, base_dir=base_dir)
    wing = wing_from_spec(spec)
    lower = settings["min_strut_width_mm"] or min_buildable_width_mm(spec)
    upper = max(lower, settings["max_strut_width_mm"] or spec.structure.strut_width_mm)
    cap_lower = max(lower, narrowest_kept_mm(spec))
    # a cap is a band under the skin, not a strut at a joint: it may grow to CAP_GROWTH x the
    # strut (the stringer caps carry the wing's bending), at most a quarter pitch
    cap_upper = max(cap_lower, min(CAP_GROWTH * upper, spec.lattice.pitch_mm / 4))
    return width_variables(spec, wing, lower, upper, span_bands=settings["span_bands"],
                           chord_bands=settings["chord_bands"],
                           by_family=settings["by_family"], stringer_cap=settings["stringer_cap"],
                           cap_lower_mm=cap_lower, cap_upper_mm=cap_upper)


def min_buildable_width_mm(spec) -> float:
    """The narrowest strut the spec's machine and sheet build (what ``structure.strut_regions``
    accepts)."""
    from fabgen.wing import min_region_strut_width_mm

    return min_region_strut_width_mm(spec)[0]


def design_choice(label: str, data: dict, base_dir: str, settings: dict, progress=None,
                  sink: list | None = None, airfoil_dat: bytes | None = None) -> ChoiceResult:
    """Optimise the widths of one discrete choice (module-level: any executor can run it);
    ``sink`` receives the iterates as they are checked. ``airfoil_dat``: the bytes of the
    spec's ``airfoil.dat_file``, for a worker that cannot see ``base_dir`` (a Dask worker on
    another machine); they are written to a private folder that stands in for it."""
    if airfoil_dat is not None:
        import copy
        import tempfile
        from pathlib import Path

        original = data["airfoil"]["dat_file"]
        with tempfile.TemporaryDirectory(prefix="fabgen-design-") as folder:
            name = Path(original).name
            (Path(folder) / name).write_bytes(airfoil_dat)
            moved = copy.deepcopy(data)
            moved["airfoil"]["dat_file"] = name
            result = design_choice(label, moved, folder, settings, progress, sink)
        iterates = tuple(dataclasses.replace(it, spec_data={
            **it.spec_data, "airfoil": {**it.spec_data["airfoil"], "dat_file": original}})
            if it.spec_data else it for it in result.iterates)
        return dataclasses.replace(result, data=data, iterates=iterates)
    from fabgen.design.optimise import optimise_widths
    from fabgen.errors import FabgenError

    if progress is None and settings.get("progress"):  # a worker: its own lines on stderr
        from fabgen.progress import Progress

        progress = Progress(force=True)
        progress.start = settings.get("progress_start", progress.start)  # the parent's clock
    try:
        variables = choice_variables(data, base_dir, settings)
    except FabgenError as exc:
        return ChoiceResult(label=label, data=data, variable_names=(), bounds_mm=(),
                            iterates=(), error=f"{getattr(exc, 'label', type(exc).__name__)}:"
                                               f" {exc}".splitlines()[0])
    iterates = optimise_widths(data, base_dir, variables, choice=label,
                               objective=settings["objective"], step_mm=settings["step_mm"],
                               outer_iterations=settings["outer_iterations"],
                               inner_iterations=settings["inner_iterations"],
                               allow_large=settings.get("allow_large", False),
                               progress=progress, sink=sink)
    return ChoiceResult(label=label, data=data, variable_names=tuple(v.name for v in variables),
                        bounds_mm=tuple((v.lower_mm, v.upper_mm) for v in variables),
                        iterates=tuple(iterates))


def design_settings(spec, *, allow_large: bool = False) -> dict:
    """The ``[design]`` table as the plain dict the workers take."""
    d = spec.design
    out = {f.name: getattr(d, f.name) for f in dataclasses.fields(d)}
    out["objective"] = d.objective.value
    out["allow_large"] = allow_large
    return out


def run_design(spec, *, jobs: int | None = None, scheduler: str | None = None,
               progress=None, allow_large: bool = False) -> DesignRun:
    """Check the spec as written, then optimise every discrete choice; Ctrl-C keeps the
    choices finished (``interrupted``)."""
    import os

    from fabgen.design.optimise import check_iterate, discrete_choices
    from fabgen.sweep import _drop_none
    from fabgen.spec import spec_to_dict

    say = progress or (lambda *_a, **_k: None)
    data = _drop_none(spec_to_dict(spec))
    settings = design_settings(spec, allow_large=allow_large)
    # local workers say each iterate on stderr, timed from the command's start (one machine,
    # one monotonic clock); Dask workers' stderr is not the user's
    settings["progress"] = bool(getattr(progress, "enabled", False)) and scheduler is None
    settings["progress_start"] = getattr(progress, "start", 0.0)
    choices = discrete_choices(data, spec.design, spec.half_span_cells * spec.lattice.pitch_mm)
    baseline, _ = check_iterate(data, spec.base_dir, (), np.zeros(0), choice="as specified",
                                outer=-1, objective=settings["objective"],
                                allow_large=allow_large)
    say(f"the spec as written: {'feasible' if baseline.feasible else 'infeasible'}"
        + (f", objective {baseline.objective:.4g}" if baseline.objective is not None else ""))
    results: dict[int, ChoiceResult] = {}
    interrupted = False
    workers = max(1, min(jobs or os.cpu_count() or 1, len(choices)))
    try:
        if scheduler is not None:
            dat = None if spec.dat_path is None else spec.dat_path.read_bytes()
            _on_dask(scheduler, choices, spec.base_dir, settings, results, say, dat)
        elif workers == 1:
            for i, (label, d) in enumerate(choices):
                sink: list = []
                try:
                    results[i] = design_choice(label, d, spec.base_dir, settings, say, sink)
                except KeyboardInterrupt:
                    if sink:  # keep the iterates checked so far
                        v = choice_variables(d, spec.base_dir, settings)
                        results[i] = ChoiceResult(
                            label=label, data=d, variable_names=tuple(x.name for x in v),
                            bounds_mm=tuple((x.lower_mm, x.upper_mm) for x in v),
                            iterates=tuple(sink))
                    raise
                _tell(say, results[i], i, len(choices))
        else:
            _on_processes(workers, choices, spec.base_dir, settings, results, say)
    except KeyboardInterrupt:
        interrupted = True
    done = tuple(results[i] for i in sorted(results))
    return DesignRun(objective=settings["objective"], baseline=baseline, choices=done,
                     interrupted=interrupted)


def _tell(say, result: ChoiceResult, i: int, n: int) -> None:
    best = result.best
    what = result.error or (f"best feasible {best.objective:.4g}" if best else "nothing feasible")
    say(f"design choice {i + 1}/{n} ({result.label}): {len(result.iterates)} iterates, {what}")


def _on_processes(workers: int, choices, base_dir: str, settings: dict, results: dict, say) -> None:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        futures = {pool.submit(design_choice, label, d, base_dir, settings): i
                   for i, (label, d) in enumerate(choices)}
        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            _tell(say, results[i], i, len(choices))
    except BaseException:  # Ctrl-C, SIGTERM: the choices running are lost, the done kept
        from fabgen.sweep import _stop_pool

        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def _on_dask(address: str, choices, base_dir: str, settings: dict, results: dict, say,
             airfoil_dat: bytes | None) -> None:
    from fabgen.sweep import SCHEDULER_CONNECT_TIMEOUT_S, _check_workers, _dask_client

    with _dask_client(address, SCHEDULER_CONNECT_TIMEOUT_S) as client:
        _check_workers(client, address)
        futures = [client.submit(design_choice, label, d, base_dir, settings, None, None,
                                 airfoil_dat, pure=False) for label, d in choices]
        for i, future in enumerate(futures):  # no default client: wait in order
            results[i] = future.result()
            _tell(say, results[i], i, len(choices))
