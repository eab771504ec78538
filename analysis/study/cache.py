"""The run cache of a sweep: what identifies a run, and its files.

Every run (the baseline and each design) is a :class:`Task` identified by a hash of its
complete inputs (:func:`task_inputs`, :func:`task_key`): the full flat parameter set, the
model (2-DOF or 3-DOF), backend, tolerances, cycles, engine speed, the pressure-trace content
(:func:`pressure_id`), the model script of the Exudyn backend and the code version. A
finished run is stored as ``DIR/runs/<hash>.json`` (:func:`write_run`), written atomically
(temp file in the same directory, then ``os.replace``); its history, when kept, as
``DIR/histories/<hash>.nc``. :func:`read_run` returns a stored record or None for a missing
or corrupt one (reported once, then recomputed), and :func:`needs_run` says whether a task
still has to run.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pistones.models.params import Params
from pistones.models.pressure import PressureTable

#: version of the run-file layout and of the hashed input description
SCHEMA = 1

#: metrics a run stores per evaluated cycle, those its backend provides (``gamma_amplitude``,
#: max |gamma| per cycle in rad: docs/model.md s.11; ``min_film_thickness``, the smallest oil
#: film in m, only a wet run has: docs/lubrication.md s.7). A run record and sweep.nc carry
#: only the metrics present, so a dry sweep's files do not change with the wet entries.
METRICS = ("et_acc_max", "et_acc_min", "eb_acc_max", "eb_acc_min", "noi_top", "noi_bottom",
           "et_ts", "et_ats", "et_ts_loading", "et_ats_loading", "max_penetration", "power_loss_mean",
           "gamma_amplitude", "spring_torque_max", "damper_torque_max", "min_film_thickness",
           # the noise at the liner and the hardware cost (docs/nvh.md)
           "a_liner_rms", "a_liner_peak", "a_liner_level", "a_liner_level_a", "slap_energy",
           "rod_force_peak", "rod_force_peak_change", "pivot_force_peak", "pivot_force_mean", "swing_envelope")


def pressure_id(pressure: PressureTable | None) -> str:
    """``"wiebe"`` (derived from the parameters) or a hash of a measured table's content."""
    if pressure is None:
        return "wiebe"
    h = hashlib.sha256()
    h.update(repr((float(pressure.theta0_deg), float(pressure.step_deg))).encode())
    h.update(np.ascontiguousarray(pressure.p, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(pressure.dp, dtype=np.float64).tobytes())
    return "table:" + h.hexdigest()[:16]


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and no spaces (NaN refused): the text a hash is taken over."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def task_inputs(params: Params, *, nes: bool, backend: str, code: str, pressure: str,
                model_sha: str | None) -> dict[str, Any]:
    """The complete description of a run that its hash is taken over."""
    flat = params.flat()
    if not nes:
        # the 2-DOF model does not read nes.* (m_t = k_t = c_t = 0): the baseline must not
        # be recomputed because the base set's default design changed
        flat = {k: v for k, v in flat.items() if not k.startswith("nes.")}
    inputs = {"schema": SCHEMA, "code": code, "backend": backend, "model_script": model_sha,
              "nes": bool(nes), "pressure": pressure, "evaluate": "stats", "params": flat}
    # a file a run reads is named by its content, not only its path (a rewritten file is another run); unset files
    # add nothing, so the keys of runs without them stay what they were
    files = {k: file_id(flat[k]) for k in INPUT_FILES if flat.get(k)}
    if files:
        inputs["files"] = files
    return inputs


#: the parameter keys naming files that a run reads (their content goes into the run's key)
INPUT_FILES = ("lube.profile_file", "lube.compliance_file")


def file_id(path: str) -> str:
    """The SHA-256 (first 16 hex digits) of a file's bytes; the parameter set has checked it reads."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def task_key(inputs: dict[str, Any]) -> str:
    """Cache key of a run: the first 24 hex digits of the SHA-256 of its canonical :func:`task_inputs`."""
    return hashlib.sha256(canonical_json(inputs).encode()).hexdigest()[:24]



@dataclass(frozen=True)
class Task:
    """One run of the sweep.

    Attributes
    ----------
    key : str
        Hash of ``inputs``; names the cache file.
    params : Params
        The run's complete parameter set (the design's ``nes.*`` values set).
    nes : bool
        3-DOF design (else the 2-DOF baseline).
    design : tuple (epsilon %, k_t Nm/rad^3, c_t Nms/rad) or None for the baseline
    backend : str
    history : bool
        Keep the last three cycles' history.
    pressure : PressureTable or None
    model : str or None
        Exudyn model script (path) for the ``exudyn`` backend.
    """

    key: str
    params: Params
    nes: bool
    design: tuple[float, float, float] | None
    backend: str = "ode"
    history: bool = False
    pressure: PressureTable | None = field(default=None, repr=False)
    model: str | None = None



def task_maker(*, backend: str, pressure, model: str | None, model_sha: str | None):
    """``(make, inputs)``: ``make(params, nes, design) -> Task`` keys each task by its hashed inputs
    (code version of ``backend``, ``pressure``'s id, the script's ``model_sha``) and records them
    in ``inputs`` (key -> inputs), as the hold-out and the spring check build their reruns."""
    from pistones.analysis.provenance import code_version

    code, pid = code_version(backend), pressure_id(pressure)
    inputs: dict[str, dict] = {}

    def make(p: Params, nes: bool, design) -> Task:
        inp = task_inputs(p, nes=nes, backend=backend, code=code, pressure=pid, model_sha=model_sha)
        key = task_key(inp)
        inputs[key] = inp
        return Task(key=key, params=p, nes=nes, design=design, backend=backend, pressure=pressure, model=model)

    return make, inputs


def atomic_write_netcdf(ds, path: Path, **kw) -> None:
    """Write an xarray Dataset as NetCDF (h5netcdf): built in memory, space checked, then
    written via a temp file and ``os.replace`` (:func:`pistones.analysis.io.write_netcdf`)."""
    from pistones.analysis.io import write_netcdf

    write_netcdf(path, ds, **kw)


#: cache files already reported as corrupt by this process (warn once each)
_WARNED: set[str] = set()


def _warn_corrupt(path: Path, why: str) -> None:
    if str(path) not in _WARNED:
        _WARNED.add(str(path))
        print(f"pistones: warning: ignoring corrupt cache file {str(path)!r} ({why}); the run is recomputed",
              file=sys.stderr, flush=True)


def _run_doc_problem(doc: Any, key: str) -> str | None:
    """Why a parsed run file is unusable (None if it is a well-formed record of ``key``)."""
    if not isinstance(doc, dict):
        return f"a JSON {type(doc).__name__}, not a run record"
    if doc.get("key") != key:
        return "its key does not match its file name"
    r = doc.get("result")
    if not isinstance(r, dict) or r.get("status") not in ("ok", "failed"):
        return "no result with status ok/failed"
    if not isinstance(r.get("cycles"), list) or not isinstance(r.get("metrics"), dict):
        return "result lacks cycles/metrics"
    n = len(r["cycles"])
    for m, vals in r["metrics"].items():
        if not isinstance(vals, list) or len(vals) != n or not all(v is None or isinstance(v, (int, float))
                                                                   for v in vals):
            return f"metric {m!r} is not a list of {n} numbers"
    if not isinstance(r.get("message", ""), str):
        return "message is not a string"
    return None


def _folder_in_the_way(path: Path) -> bool:
    """A folder where a cache file belongs (``runs/KEY.json`` made a folder): cleared so the run can be stored.

    An empty one is removed; one with content is moved aside to ``NAME.moved-aside-PID`` in
    the same cache folder, named in a warning. Either way the run is recomputed and stored
    (a folder there used to block every resume: the rename onto it failed each time).
    """
    if not path.is_dir() or path.is_symlink():
        return False
    try:
        os.rmdir(path)
        what = "removed it (it was empty)"
    except OSError:
        aside = path.with_name(f"{path.name}.moved-aside-{os.getpid()}")
        try:
            os.rename(path, aside)
        except OSError as exc:
            from pistones.analysis.guards import WriteFault

            raise WriteFault(f"cache file {str(path)!r} is a folder and cannot be moved aside "
                             f"({exc.strerror}); remove it and rerun") from None
        what = f"moved it aside to {aside.name!r}"
    print(f"pistones: warning: cache file {str(path)!r} was a folder; {what}; the run is recomputed",
          file=sys.stderr, flush=True)
    return True


def read_run(out_dir: Path, key: str) -> dict[str, Any] | None:
    """The stored record of a run, or None if absent or unreadable (then it is recomputed).

    A file that exists but is not a well-formed record (truncated, empty, garbage, valid
    JSON of the wrong shape) is reported once on stderr, naming it, and treated as missing.
    """
    path = Path(out_dir) / "runs" / f"{key}.json"
    if _folder_in_the_way(path):
        return None
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        _warn_corrupt(path, f"unreadable: {exc}")
        return None
    try:
        doc = json.loads(text)
    except ValueError as exc:
        _warn_corrupt(path, f"not JSON: {exc}")
        return None
    why = _run_doc_problem(doc, key)
    if why is not None:
        _warn_corrupt(path, why)
        return None
    return doc


def history_ok(path: Path) -> bool:
    """A stored history file opens as NetCDF with the recorded variables (else it is redone)."""
    if _folder_in_the_way(path) or not path.exists():
        return False
    try:
        import xarray as xr

        with xr.open_dataset(path, engine="h5netcdf") as ds:
            if "e_t" not in ds or ds.sizes.get("crank_angle_deg", 0) == 0:
                raise ValueError("no e_t history")
            ds["e_t"].values                                  # reads (and checks) the data
    except Exception as exc:  # h5py raises OSError, KeyError, ValueError ... on damaged files
        _warn_corrupt(path, f"not a readable history: {type(exc).__name__}")
        return False
    return True


def write_run(out_dir: Path, task: Task, inputs: dict[str, Any], rec: dict[str, Any]) -> None:
    """Store a finished run (and its history, if it has one) atomically."""
    out_dir = Path(out_dir)
    rec = dict(rec)
    hist = rec.pop("history", None)
    if hist is not None:
        enc = {v: {"zlib": True, "complevel": 4} for v in hist.data_vars}
        atomic_write_netcdf(hist, out_dir / "histories" / f"{task.key}.nc", encoding=enc)
    doc = {"key": task.key, "design": None if task.design is None else
           dict(zip(("epsilon", "k_t", "c_t"), task.design)), "inputs": inputs, "result": rec}
    from pistones.analysis.io import write_text

    write_text(out_dir / "runs" / f"{task.key}.json", json.dumps(doc, sort_keys=True))


def needs_run(out_dir: Path, task: Task, retry_failed: bool = False) -> bool:
    """Whether ``task`` has no usable stored record in ``out_dir`` (or a failed one, with ``retry_failed``)."""
    out_dir = Path(out_dir)
    doc = read_run(out_dir, task.key)
    if doc is None:
        return True
    if retry_failed and doc["result"]["status"] == "failed":
        return True
    if task.history and doc["result"]["status"] == "ok" and not history_ok(out_dir / "histories" / f"{task.key}.nc"):
        return True
    return False
