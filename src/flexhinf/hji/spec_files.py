"""Readers of spec files that treat them as data: sizes checked before allocation.

Each reader returns plain data (a TOML mapping, or a dict of NumPy arrays) or raises
:class:`~flexhinf.exceptions.SpecError`:

* :func:`read_toml`: UTF-8 text, ``tomllib``; deep nesting is an error, not a crash;
* :func:`read_npz`: the zip is opened member by member and the ``numpy.lib.format``
  header of each ``.npy`` member (shape, dtype) is read **before** its data; object dtypes
  are refused (nothing is unpickled), and the declared size must fit the caps below and
  the member's own declared length;
* :func:`read_mat`: :func:`flexhinf.matv5.list_variables` (names, shapes, MATLAB classes
  from the headers; compressed variables inflated only as far as their headers) first,
  then :func:`flexhinf.matv5.read_variables` only for numeric matrices within the caps
  (NumPy and ``zlib`` only: SciPy is not imported).

A 2 MB ``.npz`` that declares a 2 GiB array is thus refused in milliseconds instead of being
decompressed.  See ``docs/security.md``.

Variables are picked by name (:func:`read_arrays`): those a caller does not want are
neither type-checked nor loaded, only listed (``ArrayFile.ignored``), so a ``.mat`` saved
from a whole MATLAB workspace is read as it is.  Wanted variables of a non-numeric MATLAB
class (cell arrays, structs, char) are returned by name and class (``ArrayFile.unsupported``)
for the caller to refuse with the shape it expects.
"""

from __future__ import annotations

import math
import zipfile
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import MatFileError, SpecError

#: largest spec / Kronecker file read [bytes]
MAX_SPEC_BYTES = 256 * 2**20
#: largest number of elements of one array of a Kronecker file (declared in its header)
MAX_ARRAY_ELEMENTS = 2**24
#: largest number of elements of all arrays of a Kronecker file together
MAX_TOTAL_ELEMENTS = 2**25
#: largest number of arrays in a Kronecker file
MAX_ARRAYS = 64


def _check_size(source: str, name: str, shape: tuple[int, ...], total: int) -> None:
    count = math.prod(shape)
    if count > MAX_ARRAY_ELEMENTS:
        raise SpecError(f"{source}: {name} declares shape {shape} ({count} elements); at most "
                        f"{MAX_ARRAY_ELEMENTS} elements per array are read")
    if total > MAX_TOTAL_ELEMENTS:
        raise SpecError(f"{source}: the arrays declare {total} elements in all; at most "
                        f"{MAX_TOTAL_ELEMENTS} are read")


@dataclass(frozen=True)
class ArrayFile:
    """Variables read from a ``.mat`` / ``.npz`` file.

    Attributes
    ----------
    arrays : dict of str to ndarray
        The wanted numeric variables, by the name they have in the file.
    ignored : tuple of str
        Names in the file that were not wanted (not loaded, not checked).
    unsupported : dict of str to str
        Wanted variables of a non-numeric MATLAB class (``"cell"``, ``"struct"``, ``"char"``
        ...): name -> class; not loaded.
    """

    arrays: dict[str, np.ndarray]
    ignored: tuple[str, ...]
    unsupported: dict[str, str]


def read_arrays(p: Path, wanted: Callable[[str], bool] | None = None) -> ArrayFile:
    """The wanted variables of a ``.mat`` or ``.npz`` file (all when ``wanted`` is None).

    Headers are checked before any data of a wanted variable is read (see the module
    docstring); unwanted variables are listed in ``ignored`` and never loaded.
    """
    if p.suffix.lower() == ".mat":
        return _read_mat(p, wanted)
    return _read_npz(p, wanted)


def read_npz(p: Path) -> dict[str, np.ndarray]:
    """Arrays of an ``.npz`` file, each header checked before its data is read."""
    return _read_npz(p, None).arrays


def _read_npz(p: Path, wanted: Callable[[str], bool] | None) -> ArrayFile:
    out: dict[str, np.ndarray] = {}
    ignored: list[str] = []
    seen: set[str] = set()
    total = 0
    try:
        with zipfile.ZipFile(p) as zf:
            infos = zf.infolist()
            if len(infos) > MAX_ARRAYS:
                raise SpecError(f"{p.name}: {len(infos)} members; a Kronecker file holds at "
                                f"most {MAX_ARRAYS} arrays")
            for info in infos:
                name = info.filename[:-4] if info.filename.endswith(".npy") else None
                if name is None or "/" in info.filename:
                    raise SpecError(f"{p.name}: member {info.filename!r} is not an .npy "
                                    f"array of an .npz file")
                if name in seen:
                    raise SpecError(f"{p.name}: the array {name!r} appears more than once")
                seen.add(name)
                if wanted is not None and not wanted(name):
                    ignored.append(name)
                    continue
                with zf.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    if version == (1, 0):
                        shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
                    elif version in ((2, 0), (3, 0)):
                        shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
                    else:
                        raise SpecError(f"{p.name}: {name}: unsupported .npy version "
                                        f"{version}")
                    if dtype.hasobject or dtype.kind not in "biufc":
                        raise SpecError(f"{p.name}: {name} must be a numeric array, got "
                                        f"dtype {dtype}")
                    total += math.prod(shape)
                    _check_size(p.name, name, tuple(shape), total)
                    need = math.prod(shape) * dtype.itemsize
                    if info.file_size < need:
                        raise SpecError(f"{p.name}: {name} declares {need} bytes of data but "
                                        f"the member holds {info.file_size} in all")
                    fh.seek(0)
                    out[name] = np.lib.format.read_array(fh, allow_pickle=False)
    except SpecError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, ValueError, OSError,
            NotImplementedError, RuntimeError, OverflowError, TypeError) as exc:
        raise SpecError(f"{p.name}: cannot read .npz file (truncated or not an .npz "
                        f"archive?): {type(exc).__name__}: {exc}") from None
    return ArrayFile(out, tuple(ignored), {})


def read_mat(p: Path) -> dict[str, np.ndarray]:
    """Variables of a ``.mat`` file, shapes and classes checked (from the headers) first."""
    f = _read_mat(p, None)
    if f.unsupported:
        name, cls = next(iter(f.unsupported.items()))
        raise SpecError(f"{p.name}: {name} is a MATLAB {cls}; a Kronecker file holds "
                        f"real numeric matrices only")
    return f.arrays


def _read_mat(p: Path, wanted: Callable[[str], bool] | None) -> ArrayFile:
    from .. import matv5

    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise SpecError(f"cannot read spec file {str(p)!r}: {exc.strerror or exc}") from None
    # a variable's declared size [bytes] (complex doubles of the per-array cap, and headers)
    max_bytes = 16 * MAX_ARRAY_ELEMENTS + 2**16
    try:
        info = matv5.list_variables(raw, max_bytes=max_bytes)
    except MatFileError as exc:
        raise SpecError(f"{p.name}: cannot read MATLAB file: {_detail(exc)}") from None
    if len(info) > MAX_ARRAYS:
        raise SpecError(f"{p.name}: {len(info)} variables; a Kronecker file holds at most "
                        f"{MAX_ARRAYS}")
    numeric = {"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32",
               "int64", "uint64", "logical"}
    total = 0
    ignored: list[str] = []
    unsupported: dict[str, str] = {}
    names: list[str] = []
    for v in info:
        if wanted is not None and not wanted(v.name):
            ignored.append(v.name)
            continue
        if v.mclass not in numeric:
            unsupported[v.name] = v.mclass
            continue
        total += math.prod(v.shape)
        _check_size(p.name, v.name, v.shape, total)
        names.append(v.name)
    if not names:
        return ArrayFile({}, tuple(ignored), unsupported)
    try:
        data = matv5.read_variables(raw, names, max_elements=MAX_ARRAY_ELEMENTS,
                                    max_total_elements=MAX_TOTAL_ELEMENTS, max_bytes=max_bytes)
    except MatFileError as exc:
        raise SpecError(f"{p.name}: cannot read MATLAB file: {_detail(exc)}") from None
    arrays = {k: v for k, v in data.items() if isinstance(v, np.ndarray)}
    return ArrayFile(arrays, tuple(ignored), unsupported)


def _detail(exc: Exception) -> str:
    """The message of a :class:`~flexhinf.exceptions.MatFileError` without its source."""
    msg = str(exc)
    return msg.split(": ", 1)[1] if msg.startswith("MAT-file: ") else msg


def read_toml(p: Path) -> Mapping:
    """The TOML mapping of file ``p`` (``tomllib`` is imported here: a ``.npz`` / ``.mat``
    spec does not need it)."""
    import tomllib

    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"{p.name}: not a UTF-8 text file (byte {exc.object[exc.start]:#04x} "
                        f"at offset {exc.start}); a TOML spec must be UTF-8") from None
    except OSError as exc:
        raise SpecError(f"cannot read spec file {str(p)!r}: {exc.strerror or exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{p.name}: invalid TOML: {exc}") from None
    except RecursionError:
        raise SpecError(f"{p.name}: invalid TOML: arrays or tables nested too "
                        f"deeply") from None
