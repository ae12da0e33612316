"""Controller files (.json, .npz, .mat): data only, whitelisted keys, sizes checked.

Format 2 (``flexhinf-controller/2``) adds the output-feedback controllers (measurement
``"sensors"``): the arrays ``eta_exponents`` / ``eta_coefficients`` (polynomial part of the
controller's state field) and the metadata ``reference_gain`` and ``sensors``.  Static
controllers are still written as format 1, which older flexhinf versions read; the format tag
is checked before anything else, so a file of a newer format is refused with a message that
says so (a reader of format 1 refuses a format-2 file, naming its new keys).

A file holds the arrays of :class:`~flexhinf.export.data.ControllerData` (``ARRAYS``) and its
metadata (``META``): as JSON values in a ``.json`` file, and as one JSON text ``meta`` beside
the arrays in ``.npz`` (read with ``allow_pickle=False``) and MATLAB ``.mat``
(:mod:`flexhinf.matv5`: numeric arrays and one char ``meta``, no objects; no SciPy import).
Any other key is refused, nothing is evaluated, and every size is checked against
``n_meas``, ``n_states`` and the number of controls before the controller is built.  Files
are written atomically (a temporary file in the target folder, then ``os.replace``), with
the permissions the umask gives a new file.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..atomic import write_atomic
from ..exceptions import ControllerFileError
from .data import FORMAT, FORMAT_V1, ControllerData

__all__ = ["ARRAYS", "META", "SUFFIXES", "load_controller", "save_controller",
           "write_atomic"]

ARRAYS_V1 = ("F", "G", "u_exponents", "u_coefficients", "v_exponents", "v_coefficients",
             "measurement_matrix")
META_V1 = ("format", "kind", "description", "input_names", "control_names", "n_meas",
           "n_states", "gamma", "order", "measurement", "design_modes", "design_friction",
           "model_params", "model_hash", "residuals", "settings", "units", "version")
ARRAYS = ARRAYS_V1 + ("eta_exponents", "eta_coefficients")
META = META_V1 + ("reference_gain", "sensors")
#: keys by format
KEYS = {FORMAT_V1: (ARRAYS_V1, META_V1), FORMAT: (ARRAYS, META)}
#: largest n_meas / n_states / entries of one array a file may declare
MAX_DIM = 100_000
MAX_ENTRIES = 20_000_000
SUFFIXES = (".json", ".npz", ".mat")
MAX_BYTES = 256 * 1024 * 1024


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, float | np.floating):
        f = float(v)
        return f if math.isfinite(f) else ("inf" if f > 0 else "-inf" if f < 0 else "nan")
    return v


def _file_format(c: ControllerData) -> str:
    """Format 2 for output-feedback controllers, else format 1 (readable by older readers)."""
    return FORMAT if c.is_output_feedback or c.has_state_polynomial else FORMAT_V1


def _meta(c: ControllerData, fmt: str) -> dict:
    d: dict[str, Any] = {k: getattr(c, k) for k in KEYS[fmt][1] if k != "format"}
    d["format"] = fmt
    return dict(_jsonable(d))


def save_controller(c: ControllerData, path: str | Path) -> Path:
    """Write a controller file; the suffix (.json, .npz or .mat) picks the format.

    Raises
    ------
    ControllerFileError
        Unknown suffix.
    """
    path = Path(path)
    suf = path.suffix.lower()
    if suf not in SUFFIXES:
        raise ControllerFileError(f"{path}: the controller file must end in one of {SUFFIXES}, "
                                  f"got {suf!r}")
    fmt = _file_format(c)
    meta = _meta(c, fmt)
    arrays = {k: np.asarray(getattr(c, k)) for k in KEYS[fmt][0]}
    if suf == ".json":
        doc = dict(meta)
        doc.update({k: _jsonable(v) for k, v in arrays.items()})
        doc["shapes"] = {k: list(v.shape) for k, v in arrays.items()}
        return write_atomic(path, (json.dumps(doc, indent=1) + "\n").encode())
    buf = io.BytesIO()
    if suf == ".npz":
        np.savez(buf, meta=np.array(json.dumps(meta)), **arrays)  # type: ignore[arg-type]
    else:
        from ..matv5 import write_mat

        mat = {k: (v.astype(float) if v.size else np.zeros(v.shape)) for k, v in arrays.items()}
        return write_atomic(path, write_mat({"meta": json.dumps(meta), **mat}))
    return write_atomic(path, buf.getvalue())


def _shape_list(name: str, v: Any) -> tuple[int, int]:
    if not (isinstance(v, list) and all(isinstance(i, int) and 0 <= i < 10**7 for i in v)
            and len(v) == 2):
        raise ControllerFileError(f"shapes.{name}: expected two non-negative integers, got {v!r}")
    if v[0] * v[1] > MAX_ENTRIES:
        raise ControllerFileError(f"shapes.{name}: {v[0]} x {v[1]} entries exceed the limit "
                                  f"{MAX_ENTRIES}")
    return int(v[0]), int(v[1])


def _check_format(fmt: Any, path: Path) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The (arrays, meta) keys of format ``fmt``; a clear error for other formats."""
    if fmt in KEYS:
        return KEYS[fmt]
    if isinstance(fmt, str) and fmt.startswith("flexhinf-controller/"):
        raise ControllerFileError(
            f"{path}: controller file format {fmt!r} was written by a newer flexhinf; this "
            f"version ({__version__}) reads {sorted(KEYS)}: upgrade flexhinf to read it")
    raise ControllerFileError(f"{path}: format {fmt!r} is not a flexhinf controller file "
                              f"(expected one of {sorted(KEYS)})")


def _read_json(raw: bytes, path: Path) -> tuple[dict, dict]:
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ControllerFileError(f"{path}: not a JSON controller file ({exc})") from None
    if not isinstance(doc, dict):
        raise ControllerFileError(f"{path}: expected a JSON object at the top level")
    arr_keys, meta_keys = _check_format(doc.get("format"), path)
    unknown = set(doc) - set(meta_keys) - set(arr_keys) - {"shapes"}
    if unknown:
        raise ControllerFileError(f"{path}: unknown keys {sorted(unknown)}; allowed: "
                                  f"{sorted(set(meta_keys) | set(arr_keys) | {'shapes'})}")
    shapes = doc.get("shapes", {})
    if not isinstance(shapes, dict):
        raise ControllerFileError(f"{path}: 'shapes' must be an object")
    arrays = {}
    for k in arr_keys:
        if k not in doc:
            raise ControllerFileError(f"{path}: missing array {k!r}")
        try:
            a = np.array(doc[k], dtype=float)
        except (TypeError, ValueError):
            raise ControllerFileError(f"{path}: {k!r} must be a (nested) list of numbers"
                                      ) from None
        if k in shapes:
            shp = _shape_list(k, shapes[k])
            if a.size != shp[0] * shp[1]:
                raise ControllerFileError(f"{path}: {k!r} has {a.size} entries, shape {shp} "
                                          f"was declared")
            a = a.reshape(shp)
        arrays[k] = a
    meta = {k: doc[k] for k in meta_keys if k in doc}
    return meta, arrays


def _read_binary(raw: bytes, path: Path, suf: str) -> tuple[dict, dict]:
    try:
        if suf == ".npz":
            _check_npz_sizes(raw, path)
            with np.load(io.BytesIO(raw), allow_pickle=False) as z:
                contents = {k: z[k] for k in z.files}
        else:
            from ..matv5 import read_variables

            contents = read_variables(raw, max_elements=MAX_ENTRIES, max_bytes=MAX_BYTES,
                                      max_total_elements=4 * MAX_ENTRIES)
    except Exception as exc:  # any parse failure of untrusted data is a file error
        raise ControllerFileError(f"{path}: not a readable {suf} controller file "
                                  f"({type(exc).__name__}: {exc})") from None
    if "meta" not in contents:
        raise ControllerFileError(f"{path}: missing 'meta'")
    m = contents["meta"]
    if isinstance(m, str):  # .mat: a char row vector
        text = m
    elif isinstance(m, np.ndarray) and m.dtype.kind == "U":
        text = "".join(str(t) for t in m.reshape(-1))
    else:
        raise ControllerFileError(f"{path}: 'meta' must be text")
    try:
        meta = json.loads(text)
    except ValueError as exc:
        raise ControllerFileError(f"{path}: 'meta' is not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ControllerFileError(f"{path}: 'meta' must be a JSON object")
    arr_keys, meta_keys = _check_format(meta.get("format"), path)
    unknown = set(contents) - set(arr_keys) - {"meta"}
    if unknown:
        raise ControllerFileError(f"{path}: unknown keys {sorted(unknown)}; allowed: "
                                  f"{sorted(set(arr_keys) | {'meta'})}")
    if set(meta) - set(meta_keys):
        raise ControllerFileError(f"{path}: 'meta' has unknown keys "
                                  f"{sorted(set(meta) - set(meta_keys))}; allowed: "
                                  f"{list(meta_keys)}")
    arrays = {}
    for k in arr_keys:
        if k not in contents:
            raise ControllerFileError(f"{path}: missing array {k!r}")
        a = contents[k]
        if not isinstance(a, np.ndarray) or a.dtype.kind not in "iuf":
            kind = a.mclass if hasattr(a, "mclass") else type(a).__name__
            raise ControllerFileError(f"{path}: {k!r} must be numeric, got {kind}")
        if a.dtype.kind not in "iuf":
            raise ControllerFileError(f"{path}: {k!r} must be numeric, got {a.dtype}")
        arrays[k] = np.asarray(a, dtype=float)
    return meta, arrays


def _check_npz_sizes(raw: bytes, path: Path) -> None:
    """Read the .npy headers of an .npz and refuse huge or object arrays before loading."""
    import zipfile

    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        infos = zf.infolist()
        if len(infos) > 64:
            raise ControllerFileError(f"{path}: {len(infos)} members; a controller file has "
                                      f"at most {len(ARRAYS) + 1}")
        for info in infos:
            with zf.open(info) as f:
                version = np.lib.format.read_magic(f)
                read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                        else np.lib.format.read_array_header_2_0)
                shape, _, dtype = read(f)
            if dtype.hasobject:
                raise ControllerFileError(f"{path}: {info.filename}: object arrays are not "
                                          f"allowed")
            if math.prod(shape) * dtype.itemsize > MAX_BYTES or math.prod(shape) > MAX_ENTRIES:
                raise ControllerFileError(f"{path}: {info.filename}: shape {shape} is larger "
                                          f"than a controller file may hold")


def _need(meta: dict, key: str, typ: type | tuple, path: Path) -> Any:
    if key not in meta:
        raise ControllerFileError(f"{path}: missing {key!r}")
    v = meta[key]
    if not isinstance(v, typ) or isinstance(v, bool) and typ in (int, float, (int, float)):
        raise ControllerFileError(f"{path}: {key!r} must be {typ}, got {type(v).__name__}")
    return v


def _gamma(v: Any, path: Path) -> float:
    if v == "inf":
        return math.inf
    if isinstance(v, int | float) and not isinstance(v, bool):
        return float(v)
    raise ControllerFileError(f"{path}: 'gamma' must be a number or 'inf', got {v!r}")


def load_controller(path: str | Path) -> ControllerData:
    """Read a controller file written by :func:`save_controller` (data only).

    Raises
    ------
    ControllerFileError
        Unreadable file, wrong suffix or format tag, unknown keys, wrong types or sizes
        (e.g. a state ordering whose length does not fit the polynomial).
    """
    path = Path(path)
    suf = path.suffix.lower()
    if suf not in SUFFIXES:
        raise ControllerFileError(f"{path}: expected a controller file ending in one of "
                                  f"{SUFFIXES}, got {suf!r}")
    try:
        if path.stat().st_size > MAX_BYTES:
            raise ControllerFileError(f"{path}: larger than {MAX_BYTES} bytes")
        raw = path.read_bytes()
    except OSError as exc:
        raise ControllerFileError(f"{path}: cannot read ({exc.strerror})") from None
    meta, arrays = _read_json(raw, path) if suf == ".json" else _read_binary(raw, path, suf)
    _check_format(meta.get("format"), path)
    names = _need(meta, "input_names", list, path)
    cnames = _need(meta, "control_names", list, path)
    if not all(isinstance(s, str) for s in names + cnames):
        raise ControllerFileError(f"{path}: input_names / control_names must be strings")
    for key in ("n_meas", "n_states"):
        v = _need(meta, key, int, path)
        if not 0 <= v <= MAX_DIM:
            raise ControllerFileError(f"{path}: {key!r} = {v} outside 0..{MAX_DIM}")
    extra: dict[str, Any] = {}
    if "eta_exponents" in arrays:
        rg = meta.get("reference_gain", [])
        if not (isinstance(rg, list) and all(isinstance(v, int | float)
                                             and not isinstance(v, bool) for v in rg)):
            raise ControllerFileError(f"{path}: 'reference_gain' must be a list of numbers")
        sens = meta.get("sensors", [])
        if not isinstance(sens, list):
            raise ControllerFileError(f"{path}: 'sensors' must be a list of sensor tables")
        extra = dict(eta_exponents=arrays["eta_exponents"],
                     eta_coefficients=arrays["eta_coefficients"],
                     reference_gain=np.array(rg, dtype=float), sensors=tuple(sens))
    try:
        return ControllerData(
            kind=_need(meta, "kind", str, path), description=_need(meta, "description", str,
                                                                   path),
            input_names=tuple(names), control_names=tuple(cnames),
            n_meas=_need(meta, "n_meas", int, path), n_states=_need(meta, "n_states", int, path),
            F=arrays["F"], G=arrays["G"], u_exponents=arrays["u_exponents"],
            u_coefficients=arrays["u_coefficients"], v_exponents=arrays["v_exponents"],
            v_coefficients=arrays["v_coefficients"], gamma=_gamma(meta.get("gamma"), path),
            order=_need(meta, "order", int, path),
            measurement=_need(meta, "measurement", str, path),
            measurement_matrix=arrays["measurement_matrix"],
            design_modes=_need(meta, "design_modes", int, path),
            design_friction=_need(meta, "design_friction", bool, path),
            model_params=_need(meta, "model_params", dict, path),
            model_hash=_need(meta, "model_hash", str, path),
            residuals=meta.get("residuals", {}), settings=meta.get("settings", {}),
            units=meta.get("units", {}), version=str(meta.get("version", "")), **extra)
    except ControllerFileError as exc:
        raise ControllerFileError(f"{path}: {exc}") from None
