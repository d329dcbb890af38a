"""One spec parameter over a range of values: every point built, cut and checked by
:func:`fabgen.pipeline.check_wing`, as ``fabgen verify`` does.

Points run in local processes (concurrent.futures) or on a Dask distributed cluster. Workers need
fabgen installed, not the spec's folder: the airfoil ``.dat`` file's bytes travel with each task.
Rows come back in the order of the values either way. An address that is malformed, or where no
Dask scheduler answers within ``SCHEDULER_CONNECT_TIMEOUT_S``, is an input error.
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

SCHEDULER_CONNECT_TIMEOUT_S = 10.0  # an unreachable --scheduler fails after this long [s]


def set_param(data: dict, path: str, value: float) -> None:
    """Set a dotted path in a spec dict; SpecError names an unknown table (unknown fields are
    rejected by the spec's own validation, which names them)."""
    from fabgen.errors import SpecError

    keys = path.split(".")
    node = data
    for k in keys[:-1]:
        if not isinstance(node.get(k), dict):
            raise SpecError(f"--param {path}: no spec table {k!r}")
        node = node[k]
    if keys[-1] not in node:  # an optional field left at its default; parse_spec rejects typos
        node[keys[-1]] = value
        return
    node[keys[-1]] = int(value) if isinstance(node[keys[-1]], int) and float(value).is_integer() \
        else value


def sweep_point(spec_data: dict, base_dir: str, params: tuple[str, ...], value: float,
                modes: int = 1, airfoil_dat: bytes | None = None,
                allow_large: bool = False) -> dict:
    """Verify one parameter value; returns a CSV row (SI, plain Python values).

    Module-level and fed only plain data, so any executor can pickle it. ``airfoil_dat``: the
    bytes of the spec's ``airfoil.dat_file``, for a worker that cannot see ``base_dir`` (a Dask
    worker on another machine); they are written to a private folder that stands in for it.
    """
    import copy
    import tempfile

    data = copy.deepcopy(spec_data)
    for p in params:
        set_param(data, p, value)
    if airfoil_dat is None:
        return _verify_point(data, base_dir, value, modes, allow_large)
    with tempfile.TemporaryDirectory(prefix="fabgen-sweep-") as folder:
        name = Path(data["airfoil"]["dat_file"]).name
        (Path(folder) / name).write_bytes(airfoil_dat)
        data["airfoil"]["dat_file"] = name
        return _verify_point(data, folder, value, modes, allow_large)


def _verify_point(data: dict, base_dir: str, value: float, modes: int,
                  allow_large: bool = False) -> dict:
    from fabgen.pipeline import check_wing
    from fabgen.spec import parse_spec

    try:
        checked = check_wing(parse_spec(data, base_dir=base_dir), modes=modes,
                             allow_large=allow_large)
    except Exception as exc:  # noqa: BLE001 - one failed point is a row, not a lost sweep
        label = getattr(exc, "label", type(exc).__name__)
        return {"value": value, "error": f"{label}: {exc}".splitlines()[0], "passed": False}
    wing, r = checked.wing, checked.verify
    kg = r.struts_g * 1e-3
    b = r.bench
    return {"value": value, "cell_columns": int(wing.grid.n_chord),
            "struts": int(wing.lattice.n_struts), "struts_g": float(r.struts_g),
            "caps_g": float(r.caps_g),
            "lattice_g": float(r.lattice_g),
            "flexural_modulus_pa": float(b.flexural_modulus_pa),
            "spring_constant_nm_per_rad": float(b.spring_constant_nm_per_rad),
            "drive_stiffness_nm_per_rad": float(b.drive_stiffness_nm_per_rad),
            "specific_flexural_modulus_pa_per_kg": float(b.flexural_modulus_pa / kg),
            "specific_spring_constant_nm_per_rad_per_kg": float(b.spring_constant_nm_per_rad / kg),
            "specific_drive_stiffness_nm_per_rad_per_kg": float(b.drive_stiffness_nm_per_rad / kg),
            "first_frequency_hz": float(r.modes[0].frequency_hz), "first_mode": r.modes[0].label,
            **_flight_columns(r.flight),
            "actuator_margin": float(r.actuator_margin),
            "checks": [[q.name, q.value, q.limit, q.kind, q.unit, q.passed]
                       for q in r.requirements if q.limit is not None and q.value is not None],
            "passed": bool(r.passed),
            "failed_requirements": "; ".join(q.name for q in r.failed), "error": ""}


def _flight_columns(fl) -> dict:
    """Skin deflection [mm] (plate + membrane and Navier), stress ratio and buckling factor."""
    if fl is None:
        return {}
    return {"skin_deflection_mm": float(fl.skin.panel_deflection_mm),
            "skin_navier_deflection_mm": float(fl.skin.panel_navier_deflection_mm),
            "stress_ratio": float(fl.max_stress_ratio),
            "buckling_factor": float(fl.min_buckling_factor)}


#: the most sweep points without ``--allow-large`` (each is a whole verify of the wing)
MAX_POINTS = 200


def run_sweep(spec, params: list[str], values: list[float], *, jobs: int | None = None,
              scheduler: str | None = None, modes: int = 1,
              connect_timeout_s: float | None = None, allow_large: bool = False,
              progress=None) -> list[dict]:
    """All points, in the order of ``values``, locally (processes) or on a Dask cluster.

    progress : a :class:`fabgen.progress.Progress`-like callable told each finished point.

    ``scheduler``: a Dask scheduler address; ``connect_timeout_s`` [s] (default
    ``SCHEDULER_CONNECT_TIMEOUT_S``) bounds the wait for it. InputFileError names an address that
    is malformed or where no Dask scheduler answers, or a worker without this fabgen; SpecError
    a bad ``params`` path or value.
    """
    import copy

    from fabgen.errors import ProblemTooLarge, SpecError
    from fabgen.limits import check_size
    from fabgen.spec import parse_spec, spec_to_dict

    data = _drop_none(spec_to_dict(spec))  # TOML has no null: None means "field not given"
    if jobs is not None and jobs < 1:
        raise SpecError(f"--jobs = {jobs}: must be at least 1")
    if modes < 1:
        raise SpecError(f"--modes = {modes}: must be at least 1")
    if not values:
        raise SpecError("--values: give at least one value")
    if len(values) > MAX_POINTS and not allow_large:
        raise ProblemTooLarge(f"--values: {len(values)} points; at most {MAX_POINTS} without"
                              " --allow-large (each point is a whole verify)")
    for p in params:  # a field that is not in the spec is bad usage: fail before any work
        check_param_path(spec, p)
    refused = {}  # a value this wing cannot take is a row with its reason, not a lost sweep
    for i, v in enumerate(values):
        probe = copy.deepcopy(data)
        for p in params:
            set_param(probe, p, v)
        try:
            check_size(parse_spec(probe, base_dir=spec.base_dir), allow_large=allow_large)
        except (SpecError, ProblemTooLarge) as exc:
            refused[i] = {"value": v, "error": f"cannot be built: {exc}".splitlines()[0],
                          "passed": False}
    todo = [i for i in range(len(values)) if i not in refused]
    try:
        done = _run_points(spec, data, params, [values[i] for i in todo], jobs=jobs,
                           scheduler=scheduler, modes=modes,
                           connect_timeout_s=connect_timeout_s, allow_large=allow_large,
                           progress=progress)
    except BaseException as exc:  # the points done, by their index in ``values``
        if hasattr(exc, "sweep_done"):
            exc.sweep_done = {**refused, **{todo[k]: r for k, r in exc.sweep_done.items()}}
        raise
    rows = dict(refused)
    rows.update(zip(todo, done))
    return [rows[i] for i in range(len(values))]


def check_param_path(spec, path: str) -> None:
    """SpecError unless ``path`` (dotted) names a field of the spec, with the nearest names."""
    import dataclasses
    import difflib

    from fabgen.errors import SpecError

    node = spec
    for k in path.split("."):
        names = [f.name for f in dataclasses.fields(node)] if dataclasses.is_dataclass(node) \
            else []
        if k not in names:
            near = difflib.get_close_matches(k, names, n=1)
            hint = f"; did you mean {path.rsplit(k, 1)[0]}{near[0]}?" if near else ""
            raise SpecError(f"--param {path}: the spec has no field {k!r}{hint}")
        node = getattr(node, k)


def _run_points(spec, data: dict, params: list[str], values: list[float], *, jobs, scheduler,
                modes: int, connect_timeout_s, allow_large: bool, progress) -> list[dict]:
    """:func:`sweep_point` for every value, in order (locally or on a Dask cluster)."""
    if not values:
        return []
    base_dir = str(Path(spec.base_dir).resolve())  # local workers may run in another folder

    started = time.perf_counter()

    def tell(done: int) -> None:
        if progress is None:
            return
        progress.count("sweep points", done, len(values))
        if done == 1 and len(values) > 1:  # the first point gives the estimate
            each = time.perf_counter() - started
            at_once = 1 if scheduler else min(jobs or os.cpu_count() or 1, len(values))
            left = each * (len(values) - 1) / at_once
            shown = f"{left:.0f} s" if left < 120 else f"{left / 60:.0f} min"
            progress(f"about {shown} left for the other {len(values) - 1} points"
                     f" (the first took {each:.1f} s, {at_once} at a time; Ctrl-C stops and"
                     " keeps the points done)")

    if scheduler:
        airfoil_dat = spec.dat_path.read_bytes() if spec.dat_path is not None else None
        timeout_s = SCHEDULER_CONNECT_TIMEOUT_S if connect_timeout_s is None else connect_timeout_s
        with _dask_client(scheduler, timeout_s) as client:
            _check_workers(client, scheduler)
            futures = [client.submit(sweep_point, data, base_dir, tuple(params), v, modes,
                                     airfoil_dat, allow_large, pure=False) for v in values]
            for k, future in enumerate(futures, start=1):  # no default client: wait in order
                future.result()
                tell(k)
            return client.gather(futures)  # in the order of futures, i.e. of values
    args = (data, base_dir, tuple(params))
    jobs = jobs or os.cpu_count() or 1
    if jobs == 1 or len(values) == 1:
        rows = []
        try:
            for v in values:
                rows.append(sweep_point(*args, v, modes, None, allow_large))
                tell(len(rows))
        except BaseException as exc:  # Ctrl-C, SIGTERM: the points done go with it
            exc.sweep_done = dict(enumerate(rows))
            raise
        return rows
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=min(jobs, len(values)))
    try:
        futures = [pool.submit(sweep_point, *args, v, modes, None, allow_large) for v in values]
        for k, _ in enumerate(as_completed(futures), start=1):
            tell(k)
        rows = [f.result() for f in futures]
    except BaseException as exc:  # Ctrl-C, SIGTERM: the queued points are cancelled, the
        _stop_pool(pool)  # workers end, and the points done go with the exception
        exc.sweep_done = {i: f.result() for i, f in enumerate(futures)
                          if f.done() and not f.cancelled() and f.exception() is None}
        raise
    pool.shutdown(wait=True)
    return rows


def _stop_pool(pool) -> None:
    """Cancel every queued point and end the pool's workers now (not after the queue)."""
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(timeout=5)


def _dask_client(address: str, timeout_s: float):
    """A Dask Client connected to ``address`` within ``timeout_s`` [s], not made the default."""
    from fabgen.errors import InputFileError, SpecError

    try:
        from dask.distributed import Client
    except ImportError:
        raise SpecError("--scheduler needs Dask: pip install \"dask[distributed]\"") from None
    try:
        _check_scheduler(address, timeout_s)
        return Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, ValueError) as exc:  # OSError covers TimeoutError; ValueError a bad address
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputFileError(f"--scheduler {address}: cannot connect to a Dask scheduler"
                             f" ({reason})") from None


def _check_workers(client, address: str) -> None:
    """InputFileError unless every worker now connected imports the fabgen version running here.

    A worker that cannot unpickle a task (no fabgen) dies of it, and the sweep would then wait
    for workers forever; another version may not take this one's arguments. Workers that join
    later (an adaptive cluster) are not checked.
    """
    import fabgen
    from fabgen.errors import InputFileError

    def worker_fabgen_version() -> str | None:  # nested: cloudpickle sends it by value
        try:
            import fabgen
        except ImportError:
            return None
        return fabgen.__version__

    for worker, version in sorted(client.run(worker_fabgen_version).items()):
        if version != fabgen.__version__:
            found = "cannot import fabgen" if version is None else f"runs fabgen {version}"
            raise InputFileError(f"--scheduler {address}: worker {worker} {found}; every worker"
                                 f" needs fabgen {fabgen.__version__}")


def _check_scheduler(address: str, timeout_s: float) -> None:
    """Ask ``address`` who it is, in Dask's protocol, within ``timeout_s`` [s].

    ``Client(timeout=...)`` bounds the TCP connect but not the handshake after it: a port that
    accepts and stays silent (a web server, the dashboard's port) hangs it, one that answers in
    another protocol (HTTP, SSH) fails it with a MemoryError or struct.error, a worker's address
    with a remote TypeError, and a Client that failed half-way is closed only at exit, after a
    long wait. Raises ValueError (malformed address, a worker's) or OSError (refused, unknown
    host, no answer in time, not Dask).
    """
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from distributed.comm import connect, get_address_host_port

    if not address.startswith("inproc://"):  # in-process clusters have no host and port
        get_address_host_port(address)  # ValueError: unknown scheme, no port

    async def identity() -> dict:
        comm = await connect(address, timeout=timeout_s)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            await comm.close()

    async def bounded() -> dict:
        try:
            return await asyncio.wait_for(identity(), timeout_s)
        except TimeoutError:
            raise TimeoutError(f"no answer within {timeout_s:g} s") from None
        except OSError:
            raise
        except Exception:  # noqa: BLE001 - whatever another protocol's bytes decode to
            raise OSError("what answers there is not a Dask scheduler: another protocol, or a"
                          " proxy or firewall in the way of an unreachable address") from None

    with ThreadPoolExecutor(1) as pool:  # its own event loop, even if the caller runs one
        who = pool.submit(asyncio.run, bounded()).result()
    kind = who.get("type") if isinstance(who, dict) else None
    if kind in ("Worker", "Nanny"):
        raise ValueError(f"a Dask {kind.lower()} answers there, not the scheduler")


def _drop_none(data):
    if isinstance(data, dict):
        return {k: _drop_none(v) for k, v in data.items() if v is not None}
    if isinstance(data, list):
        return [_drop_none(v) for v in data]
    return data


