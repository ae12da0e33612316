r"""A whitelisted reader and a small writer of MATLAB MAT-files, level 5 (v5 / v6 / v7).

NumPy and the standard library (``struct``, ``zlib``) only: reading a ``.mat`` spec does not
import SciPy (``scipy.io`` imports ``scipy.sparse`` and SciPy's array-API layer, about
0.4 s of a whole ``flexhinf hji`` process).

Format reference: The MathWorks, *MATLAB MAT-File Format* (``matfile_format.pdf``),
chapter 1 "Level 5 MAT-File Format":

* a 128-byte header: 116 bytes of text, an 8-byte subsystem offset, the version ``0x0100``
  and the endian indicator ``MI`` written as a 16-bit integer (bytes ``IM`` in a
  little-endian file, ``MI`` in a big-endian one);
* then data elements, each an 8-byte tag (``uint32`` type, ``uint32`` byte count) and its
  data, padded to 8 bytes inside a matrix; or the 4-byte *small data element* form (byte
  count in the upper 16 bits of the first word, at most 4 bytes of data in the second);
* top-level elements are ``miMATRIX`` (type 14) or, in v7 files, ``miCOMPRESSED`` (type 15,
  a zlib stream holding one ``miMATRIX``);
* an ``miMATRIX`` holds array flags (class, complex / global / logical bits), dimensions
  (``miINT32``, at least two), the name (``miINT8``) and the class's data: for numeric
  classes a real and, if complex, an imaginary part in any numeric storage type (MATLAB
  stores doubles compactly as smaller integer types), for ``char`` the characters
  (``miUTF8`` / ``miUTF16`` / ``miUINT16`` ...), for cells one ``miMATRIX`` per element,
  all in column-major (Fortran) order.

What is read (the whitelist): numeric classes (double, single, int8 ... uint64, as their
class's NumPy dtype; complex as complex64 / complex128), logical (``bool``), char (a
``str``; a char matrix of several rows as a NumPy array of row strings, as
:func:`scipy.io.loadmat` gives), cell arrays (an object array, elements read recursively,
at most :data:`MAX_DEPTH` deep).  Struct, object, sparse, function-handle and opaque
(classdef) variables are recognised by class and returned as :class:`NotLoaded` (never
parsed), so a caller can say "X is a MATLAB struct; expected ...".  Level-4 files and
v7.3 (HDF5) files are refused with a message that says how to save the file instead.

Safety: the file is data.  Every declared size (byte counts, dimensions, the inflated size
of a compressed element) is checked against the bytes present and the caller's caps
(``max_elements`` per array, ``max_total_elements`` for all arrays read, ``max_bytes`` per
variable) **before** memory is allocated for it; compressed elements are inflated
incrementally (``zlib.decompressobj().decompress(data, max_length)``), so a small file that
inflates to gigabytes is refused after a few bytes.  A complete zlib stream that inflates to
less than its inner tag declares is accepted, its contents checked against the bytes
inflated (Octave 7.3 declares 4 bytes too many for a short char matrix; SciPy reads such
elements too).
Every malformed input raises :class:`~flexhinf.exceptions.MatFileError` naming what is
wrong.  Arrays read hold the values of ``scipy.io.loadmat(path, squeeze_me=False)`` bit
for bit, with the dtype ``mat_dtype=True`` gives (the class's; complex arrays keep their
imaginary part, which ``mat_dtype=True`` drops), C-contiguous in native byte order (tested,
``tests/test_matv5.py``).
"""

from __future__ import annotations

import math
import os
import re
import struct
import time
import zlib
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .exceptions import ArgumentError, MatFileError

__all__ = ["MAX_DEPTH", "MatVariable", "NotLoaded", "MatValue", "list_variables",
           "read_variables", "write_mat"]

#: deepest nesting of cell arrays read
MAX_DEPTH = 32
#: default cap on the elements of one array (declared dimensions)
DEFAULT_MAX_ELEMENTS = 2**24
#: default cap on the elements of all arrays read together (cell elements included)
DEFAULT_MAX_TOTAL_ELEMENTS = 2**26
#: default cap on the bytes of one variable (its declared, inflated ``miMATRIX`` size)
DEFAULT_MAX_BYTES = 2**28

# data types (MAT-File Format, table 1-1)
_MI: dict[int, tuple[str, str]] = {1: ("miINT8", "i1"), 2: ("miUINT8", "u1"),
                                   3: ("miINT16", "i2"), 4: ("miUINT16", "u2"),
                                   5: ("miINT32", "i4"), 6: ("miUINT32", "u4"),
                                   7: ("miSINGLE", "f4"), 9: ("miDOUBLE", "f8"),
                                   12: ("miINT64", "i8"), 13: ("miUINT64", "u8")}
_MI_MATRIX, _MI_COMPRESSED, _MI_UTF8, _MI_UTF16, _MI_UTF32 = 14, 15, 16, 17, 18
# array classes (MAT-File Format, table 1-3): code -> (name, NumPy dtype of the class)
_CLASSES: dict[int, tuple[str, str]] = {
    1: ("cell", ""), 2: ("struct", ""), 3: ("object", ""), 4: ("char", ""),
    5: ("sparse", ""), 6: ("double", "f8"), 7: ("single", "f4"), 8: ("int8", "i1"),
    9: ("uint8", "u1"), 10: ("int16", "i2"), 11: ("uint16", "u2"), 12: ("int32", "i4"),
    13: ("uint32", "u4"), 14: ("int64", "i8"), 15: ("uint64", "u8"),
    16: ("function", ""), 17: ("opaque", "")}
_CELL, _CHAR, _OPAQUE = 1, 4, 17
#: bytes of a compressed variable first inflated to read its header (flags, dimensions,
#: name: about 100 bytes); a longer header is read from the whole variable
_HEAD = 4096
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")


@dataclass(frozen=True)
class MatVariable:
    """One variable of a MAT-file, from its header (``scipy.io.whosmat``'s triple).

    Attributes
    ----------
    name : str
        Variable name (``"__function_workspace__"`` for MATLAB's nameless subsystem data).
    shape : tuple of int
        Dimensions as MATLAB's ``size`` gives them (``()`` for opaque objects).
    mclass : str
        ``"double"``, ``"single"``, ``"int8"`` ... ``"uint64"``, ``"logical"``, ``"char"``,
        ``"cell"``, ``"struct"``, ``"object"``, ``"sparse"``, ``"function"`` or ``"opaque"``.
    complex : bool
        The complex flag of the array flags.
    """

    name: str
    shape: tuple[int, ...]
    mclass: str
    complex: bool


@dataclass(frozen=True)
class NotLoaded:
    """A value of a class that is recognised but not parsed (struct, object, sparse,
    function handle, opaque); ``mclass`` and ``shape`` as in :class:`MatVariable`."""

    mclass: str
    shape: tuple[int, ...]


#: a value read: a numeric / logical array, a char string (or array of row strings), a cell
#: (object array of values) or a :class:`NotLoaded`
MatValue = NDArray[np.generic] | str | NotLoaded


@dataclass(frozen=True)
class _Header:
    mclass: int
    complex: bool
    logical: bool
    shape: tuple[int, ...]
    name: str
    data: int  # offset of the first data element after the name


class _Reader:
    """Elements of one byte buffer in one byte order; ``where`` names it in messages."""

    def __init__(self, data: bytes | bytearray | memoryview, bo: str, where: str,
                 budget: list[int] | None = None):
        self.data = memoryview(data)
        #: elements that may still be read (all arrays together), shared by the readers of
        #: one file
        #: ([remaining, cap])
        self.budget = [DEFAULT_MAX_TOTAL_ELEMENTS] * 2 if budget is None else budget
        self.bo = bo
        self.where = where
        self.u32 = struct.Struct(bo + "I")

    def fail(self, msg: str) -> MatFileError:
        return MatFileError(f"{self.where}: {msg}")

    def tag(self, pos: int, end: int) -> tuple[int, int, int, int]:
        """(type, byte count, data offset, offset of the next element padded to 8)."""
        if pos + 8 > end:
            raise self.fail(f"truncated: a data element tag at byte {pos} needs 8 bytes, "
                            f"{max(end - pos, 0)} are left")
        (w,) = self.u32.unpack_from(self.data, pos)
        if w >> 16:  # small data element: (count << 16 | type), data in the next 4 bytes
            mtype, n = w & 0xFFFF, w >> 16
            if n > 4:
                raise self.fail(f"bad small data element tag at byte {pos}: {n} bytes "
                                f"declared, at most 4 fit")
            return mtype, n, pos + 4, pos + 8
        (n,) = self.u32.unpack_from(self.data, pos + 4)
        if pos + 8 + n > end:
            raise self.fail(f"truncated or bad tag: the element at byte {pos} declares {n} "
                            f"bytes, {end - pos - 8} are left")
        return w, n, pos + 8, pos + 8 + n + (-n % 8)

    def header(self, start: int, end: int) -> _Header:
        """The array flags, dimensions and name of the ``miMATRIX`` data [start, end)."""
        t, n, d, pos = self.tag(start, end)
        if t != 6 or n != 8:
            raise self.fail(f"bad array flags at byte {start}: expected miUINT32 of 8 bytes, "
                            f"got type {t} with {n} bytes")
        (flags,) = self.u32.unpack_from(self.data, d)
        cls = flags & 0xFF
        if cls not in _CLASSES:
            raise self.fail(f"unknown array class {cls} at byte {start} (MAT-File Format "
                            f"classes are 1..17)")
        cplx, logical = bool(flags & 0x800), bool(flags & 0x200)
        shape: tuple[int, ...] = ()
        if cls != _OPAQUE:  # opaque objects have no dimensions (name, then object data)
            t, n, d, pos = self.tag(pos, end)
            if t != 5 or n % 4 or n < 8:
                raise self.fail(f"bad dimensions at byte {d - 8}: expected miINT32 with at "
                                f"least 2 values, got type {t} with {n} bytes")
            dims = struct.unpack_from(f"{self.bo}{n // 4}i", self.data, d)
            if min(dims) < 0:
                raise self.fail(f"negative dimension in {dims}")
            shape = tuple(dims)
        t, n, d, pos = self.tag(pos, end)
        if t not in (1, 2, _MI_UTF8):
            raise self.fail(f"bad array name at byte {d - 8}: expected miINT8, got type {t}")
        name = bytes(self.data[d:d + n]).decode("latin1")
        return _Header(cls, cplx, logical, shape, name, pos)

    def numeric(self, pos: int, end: int, count: int, what: str) -> tuple[NDArray[np.generic],
                                                                        int]:
        t, n, d, nxt = self.tag(pos, end)
        if t not in _MI:
            raise self.fail(f"{what}: unknown numeric storage type {t} at byte {pos} "
                            f"(allowed: {', '.join(v[0] for v in _MI.values())})")
        dt = np.dtype(self.bo + _MI[t][1])
        if n != count * dt.itemsize:
            raise self.fail(f"{what}: the dimensions declare {count} elements but the data "
                            f"({_MI[t][0]}) holds {n} bytes ({n / dt.itemsize:g} elements)")
        return np.frombuffer(self.data, dt, count, d), nxt

    def value(self, h: _Header, end: int, depth: int, max_elements: int) -> MatValue:
        """The value of the matrix whose header is ``h`` (data up to ``end``)."""
        name, cls = _CLASSES[h.mclass]
        what = h.name or "(cell element)"
        if not cls and h.mclass not in (_CELL, _CHAR):
            return NotLoaded(name, h.shape)
        if len(h.shape) > 64:
            raise self.fail(f"{what} has {len(h.shape)} dimensions; NumPy arrays have at "
                            f"most 64")
        if math.prod(max(d, 1) for d in h.shape) > 2**58:  # NumPy's limit, empty or not
            raise self.fail(f"{what}: dimensions {h.shape} are too large for an array")
        count = math.prod(h.shape)
        if count > max_elements:
            raise self.fail(f"{what} declares shape {h.shape} ({count} elements); at most "
                            f"{max_elements} are read")
        self.budget[0] -= count
        if self.budget[0] < 0:
            raise self.fail(f"{what}: the arrays read declare more than {self.budget[1]} "
                            f"elements in all; at most {self.budget[1]} are read")
        if h.mclass == _CELL:
            if depth >= MAX_DEPTH:
                raise self.fail(f"{what}: cell arrays nested more than {MAX_DEPTH} deep")
            out = np.empty(count, dtype=object)
            pos = h.data
            for i in range(count):
                t, n, d, pos = self.tag(pos, end)
                if t != _MI_MATRIX:
                    raise self.fail(f"{what}: cell element {i} is of type {t}, expected "
                                    f"miMATRIX ({_MI_MATRIX})")
                if n == 0:  # an empty element: [] (MAT-File Format: "empty arrays")
                    out[i] = np.zeros((0, 0))
                    continue
                out[i] = self.value(self.header(d, d + n), d + n, depth + 1, max_elements)
            return out.reshape(h.shape, order="F")
        if h.mclass == _CHAR:
            return self.chars(h, end, count, what)
        real, pos = self.numeric(h.data, end, count, what)
        dtype = np.dtype(bool if h.logical else cls)
        if h.complex and not h.logical:
            dtype = np.dtype(np.complex64 if cls == "f4" else np.complex128)
        out_arr = np.empty(h.shape, dtype)  # C order, native; one copy from column-major
        if h.logical:
            np.not_equal(real.reshape(h.shape, order="F"), 0, out=out_arr)
        elif h.complex:
            imag, _ = self.numeric(pos, end, count, what + " (imaginary part)")
            out_arr.real = real.reshape(h.shape, order="F")
            out_arr.imag = imag.reshape(h.shape, order="F")
        else:
            out_arr[...] = real.reshape(h.shape, order="F")
        return out_arr

    def chars(self, h: _Header, end: int, count: int, what: str) -> MatValue:
        t, n, d, _ = self.tag(h.data, end)
        raw = bytes(self.data[d:d + n])
        try:
            if t == _MI_UTF8:
                text = raw.decode("utf-8")
            elif t == _MI_UTF32:
                text = raw.decode("utf-32-le" if self.bo == "<" else "utf-32-be")
            elif t in (_MI_UTF16, 3, 4):  # code units kept one by one (as MATLAB counts)
                text = "".join(map(chr, np.frombuffer(raw, self.bo + "u2").tolist()))
            elif t in (1, 2):
                text = raw.decode("latin1")
            else:
                raise self.fail(f"{what}: char data of storage type {t} (allowed: miUTF8, "
                                f"miUTF16, miUTF32, miUINT16, miUINT8)")
        except (UnicodeDecodeError, ValueError) as exc:
            if isinstance(exc, MatFileError):
                raise
            raise self.fail(f"{what}: char data is not valid text ({exc})") from None
        if len(text) != count:
            raise self.fail(f"{what}: the dimensions {h.shape} declare {count} characters, "
                            f"the data holds {len(text)}")
        if len(h.shape) == 2 and h.shape[0] <= 1:
            return text
        cols = np.array(list(text), dtype="U1").reshape(h.shape, order="F")
        rows = np.array(["".join(r) for r in cols.reshape(-1, h.shape[-1])])
        return rows.reshape(h.shape[:-1])


def _file(data: bytes, where: str) -> _Reader:
    """The reader of a whole MAT-file after its header checks."""
    if len(data) >= 4 and 0 in data[:4]:
        raise MatFileError(f"{where}: a MAT-file of level 4 (MATLAB v4), or not a MAT-file; "
                           f"only level-5 files are read: save it with save(..., '-v7') "
                           f"or '-v6'")
    if len(data) < 128:
        raise MatFileError(f"{where}: truncated: {len(data)} bytes, a MAT-file header has 128")
    if data[:8] == b"\x89HDF\r\n\x1a\n" or data[512:520] == b"\x89HDF\r\n\x1a\n":
        raise MatFileError(f"{where}: a MAT-file v7.3 (HDF5) is not read: save it with "
                           f"save(..., '-v7')")
    ind = bytes(data[126:128])
    if ind not in (b"IM", b"MI"):
        raise MatFileError(f"{where}: not a MAT-file (endian indicator {ind!r}, expected "
                           f"'IM' or 'MI')")
    bo = "<" if ind == b"IM" else ">"
    (version,) = struct.unpack_from(bo + "H", data, 124)
    if version == 0x0200:
        raise MatFileError(f"{where}: a MAT-file v7.3 (HDF5) is not read: save it with "
                           f"save(..., '-v7')")
    if version != 0x0100:
        raise MatFileError(f"{where}: MAT-file version {version:#06x}, expected 0x0100 "
                           f"(level 5)")
    return _Reader(data, bo, where)


def _inflate(f: _Reader, d: int, n: int, limit: int | None, max_bytes: int,
             what: str) -> tuple[memoryview, int]:
    """(data, declared size) of the ``miMATRIX`` inflated from the compressed element data
    [d, d+n), without its 8-byte tag: only the first ``limit`` bytes (a header) when
    ``limit`` is given.  The declared size is checked against ``max_bytes`` before more than
    the tag is inflated.  The input is fed in small pieces until the size is known (zlib
    copies the unconsumed input of each call); the whole element is then inflated by a
    fresh stream in one call."""
    z = zlib.decompressobj()
    src = f.data[d:d + n]
    fed = 0

    def inflate(need: int, step: int) -> list[bytes]:
        nonlocal fed
        parts: list[bytes] = []
        got = 0
        while got < need and not z.eof:
            data: bytes | memoryview = z.unconsumed_tail
            if not data:
                if fed >= n:
                    break
                data, fed = src[fed:fed + step], fed + step
            parts.append(z.decompress(data, need - got))
            got += len(parts[-1])
        return parts

    try:
        tag = b"".join(inflate(8, 256))
        if len(tag) < 8:
            raise f.fail(f"truncated compressed element at byte {d - 8}")
        t, size = struct.unpack_from(f.bo + "II", tag)
        if t != _MI_MATRIX:
            raise f.fail(f"the compressed element at byte {d - 8} holds type {t}, expected "
                         f"miMATRIX ({_MI_MATRIX})")
        if size + 8 > max_bytes:
            raise f.fail(f"{what}: the compressed element at byte {d - 8} declares {size} "
                         f"bytes; at most {max_bytes} are read")
        if limit is None:  # all of it: a fresh stream in one call, one buffer, no join
            z = zlib.decompressobj()
            need = 8 + size
            out = memoryview(z.decompress(src, need))
            got = len(out)
            out = out[8:]
        else:
            need = min(size, limit)
            out = memoryview(b"".join(inflate(need, 4096)))
            got = len(out)
    except zlib.error as exc:
        raise f.fail(f"corrupt compressed element at byte {d - 8}: {exc}") from None
    if got < need and not z.eof:
        raise f.fail(f"truncated compressed element at byte {d - 8}: {size} bytes declared, "
                     f"{got - (8 if limit is None else 0)} inflated")
    # a complete stream that inflates to less than its tag declares is accepted (Octave 7
    # declares 4 bytes too many for a char matrix stored as a small element); its
    # sub-elements are then checked against the bytes inflated
    return out, size


def _compressed_header(f: _Reader, d: int, n: int, max_bytes: int, pos: int
                       ) -> tuple[_Reader, int, _Header]:
    """(reader of the first inflated bytes, declared size, header) of the compressed element
    at ``pos`` (data [d, d+n)); only its first :data:`_HEAD` bytes are inflated unless the
    header is longer."""
    raw, size = _inflate(f, d, n, _HEAD, max_bytes, f"element at byte {pos}")
    r = _Reader(raw, f.bo, f.where, f.budget)
    try:
        return r, size, r.header(0, min(size, len(raw)))
    except MatFileError:
        if len(raw) >= size:
            raise
    r = _Reader(_inflate(f, d, n, None, max_bytes, f"element at byte {pos}")[0], f.bo, f.where,
                f.budget)
    return r, size, r.header(0, min(size, len(r.data)))


def _elements(f: _Reader, max_bytes: int
              ) -> list[tuple[_Reader, int, int]]:
    """(reader, start, end) of the ``miMATRIX`` data of each top-level element; compressed
    elements are inflated as far as their headers."""
    out: list[tuple[_Reader, int, int]] = []
    pos, end = 128, len(f.data)
    while pos < end:
        if end - pos < 8:  # trailing padding written by some tools
            if any(f.data[pos:end]):
                raise f.fail(f"truncated: {end - pos} bytes after the last element")
            break
        t, n, d, _ = f.tag(pos, end)
        if t == _MI_COMPRESSED:
            r, size, _ = _compressed_header(f, d, n, max_bytes, pos)
            out.append((r, 0, min(size, len(r.data))))
        elif t == _MI_MATRIX:
            if n + 8 > max_bytes:
                raise f.fail(f"the element at byte {pos} declares {n} bytes; at most "
                             f"{max_bytes} are read")
            out.append((f, d, d + n))
        else:
            raise f.fail(f"unexpected top-level element of type {t} at byte {pos} (expected "
                         f"miMATRIX {_MI_MATRIX} or miCOMPRESSED {_MI_COMPRESSED})")
        pos = d + n  # top-level elements: no padding beyond their byte count
    return out


def _source(source: bytes | str | os.PathLike[str]) -> tuple[bytes, str]:
    if isinstance(source, bytes | bytearray):
        return bytes(source), "MAT-file"
    p = Path(source)
    try:
        return p.read_bytes(), p.name
    except OSError as exc:
        raise MatFileError(f"{p}: cannot read ({exc.strerror or exc})") from None


def _name(h: _Header) -> str:
    return h.name or "__function_workspace__"


def list_variables(source: bytes | str | os.PathLike[str], *, max_bytes: int = DEFAULT_MAX_BYTES
                   ) -> tuple[MatVariable, ...]:
    """Names, shapes and classes of the variables of a MAT-file, from their headers only
    (the replacement of :func:`scipy.io.whosmat`; compressed elements are inflated only as
    far as their headers).

    Parameters
    ----------
    source : bytes or path
        The file's bytes, or its path.
    max_bytes : int
        Largest declared size of one variable [bytes]; larger ones are refused.

    Raises
    ------
    MatFileError
        Not a level-5 MAT-file, or a malformed / truncated one (the message says what).
    """
    data, where = _source(source)
    f = _file(data, where)
    out = []
    for r, s, e in _elements(f, max_bytes):
        h = r.header(s, e)
        cls = "logical" if h.logical else _CLASSES[h.mclass][0]
        out.append(MatVariable(_name(h), h.shape, cls, h.complex))
    return tuple(out)


def read_variables(source: bytes | str | os.PathLike[str], names: Collection[str] | None = None, *,
                   max_elements: int = DEFAULT_MAX_ELEMENTS,
                   max_total_elements: int = DEFAULT_MAX_TOTAL_ELEMENTS,
                   max_bytes: int = DEFAULT_MAX_BYTES) -> dict[str, MatValue]:
    """The variables ``names`` (all when None) of a MAT-file, by name.

    Unwanted variables are skipped by their byte counts (a compressed one is not inflated).
    Values are described in the module docstring; column-major data are returned as
    C-contiguous arrays of the same shape and values as MATLAB's.

    Parameters
    ----------
    source : bytes or path
        The file's bytes, or its path.
    names : collection of str, optional
        Variables to read; names not in the file are simply absent from the result.
    max_elements : int
        Largest number of elements of one array (declared dimensions, checked before its
        data is read; also per cell element).
    max_total_elements : int
        Largest number of elements of all arrays read together (cell elements included),
        checked likewise: a file of compactly stored doubles (one byte each) cannot make the
        reader allocate more than this many values.
    max_bytes : int
        Largest declared size of one variable [bytes] (checked before it is inflated).

    Raises
    ------
    MatFileError
        Not a level-5 MAT-file, a malformed / truncated one, or a declared size beyond the
        caps (the message names the variable and the cap).
    """
    data, where = _source(source)
    f = _file(data, where)
    f.budget[:] = [max_total_elements, max_total_elements]
    want = None if names is None else set(names)
    out: dict[str, MatValue] = {}
    pos, end = 128, len(data)
    while pos < end:
        if end - pos < 8:
            if any(data[pos:end]):
                raise f.fail(f"truncated: {end - pos} bytes after the last element")
            break
        t, n, d, _ = f.tag(pos, end)
        if t not in (_MI_MATRIX, _MI_COMPRESSED):
            raise f.fail(f"unexpected top-level element of type {t} at byte {pos} (expected "
                         f"miMATRIX {_MI_MATRIX} or miCOMPRESSED {_MI_COMPRESSED})")
        r, s, e = f, d, d + n
        if t == _MI_COMPRESSED:
            r, size, h = _compressed_header(f, d, n, max_bytes, pos)
            s = 0
            if (want is None or _name(h) in want) and len(r.data) < size:
                r = _Reader(_inflate(f, d, n, None, max_bytes, _name(h))[0], f.bo, where,
                            f.budget)
            e = min(size, len(r.data))
        else:
            if n + 8 > max_bytes:
                raise f.fail(f"the element at byte {pos} declares {n} bytes; at most "
                             f"{max_bytes} are read")
            h = f.header(s, e)
        if want is None or _name(h) in want:
            h = r.header(s, e)
            if _name(h) in out:
                raise f.fail(f"the variable {_name(h)!r} appears more than once")
            out[_name(h)] = r.value(h, e, 0, max_elements)
        pos = d + n
    return out


# ------------------------------------------------------------------------------- writer
def _element(mtype: int, payload: bytes) -> bytes:
    if len(payload) <= 4 and mtype != _MI_MATRIX:  # small data element form
        return struct.pack("<HH", mtype, len(payload)) + payload.ljust(4, b"\0")
    return struct.pack("<II", mtype, len(payload)) + payload + b"\0" * (-len(payload) % 8)


#: dtype (without byte order) -> class code written; bool is a logical uint8
_WRITE_CLASSES = {"f8": 6, "f4": 7, "i1": 8, "u1": 9, "i2": 10, "u2": 11, "i4": 12,
                  "u4": 13, "i8": 14, "u8": 15, "b1": 9}
#: class code -> (little-endian storage dtype, miTYPE)
_STORE = {6: ("<f8", 9), 7: ("<f4", 7), 8: ("<i1", 1), 9: ("<u1", 2), 10: ("<i2", 3),
          11: ("<u2", 4), 12: ("<i4", 5), 13: ("<u4", 6), 14: ("<i8", 12), 15: ("<u8", 13)}


def _matrix(name: str, value: object) -> bytes:
    """One ``miMATRIX`` element (little-endian) of a real numeric / logical array (its own
    class, as ``scipy.io.savemat`` writes it), a char string or a cell row vector of char
    strings."""
    logical = False
    if isinstance(value, str):
        units = np.frombuffer(value.encode("utf-16-le"), "<u2")
        cls, dims, body = _CHAR, (1 if units.size else 0, units.size), \
            _element(4, units.tobytes())
    elif isinstance(value, list | tuple) and all(isinstance(v, str) for v in value):
        cls, dims = _CELL, (1, len(value))
        body = b"".join(_matrix("", v) for v in value)
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError) as exc:
            raise ArgumentError(f"{name}: cannot be written to a MAT-file ({exc})") from None
        code = _WRITE_CLASSES.get(arr.dtype.str[1:])
        if code is None:
            raise ArgumentError(f"{name}: dtype {arr.dtype} cannot be written to a MAT-file; "
                                f"allowed: real numbers (float64/32, int8..uint64, bool), a "
                                f"str, a list of str")
        if arr.ndim < 2:  # as scipy.io.savemat(oned_as="row"): a row vector
            arr = arr.reshape(1, -1)
        cls, dims = code, arr.shape
        store, mi = ("<u1", 2) if arr.dtype.kind == "b" else _STORE[code]
        body = _element(mi, np.asarray(arr, store).tobytes(order="F"))
        logical = arr.dtype.kind == "b"
    flags = _element(6, struct.pack("<II", cls | (0x200 if logical else 0), 0))
    head = flags + _element(5, struct.pack(f"<{len(dims)}i", *dims)) \
        + _element(1, name.encode("ascii"))
    return _element(_MI_MATRIX, head + body)


def write_mat(variables: Mapping[str, object], *,
              compress: bool = True) -> bytes:
    """The bytes of a level-5 MAT-file (v7 with ``compress``, else v6) holding
    ``variables``; the caller writes them (atomically).

    Values: real numeric arrays and numbers (float64 as double, float32 as single, integer
    dtypes as their MATLAB class, bool as logical; 0-d and 1-d arrays as row vectors, as
    ``scipy.io.savemat`` does by default; N-d as N-d; Python floats / ints become double /
    int64 as NumPy makes them), ``str`` (a char row vector) and lists / tuples of ``str``
    (a cell row vector of char).

    Raises
    ------
    ArgumentError
        A name that is not a MATLAB variable name, or a value of another kind.
    """
    text = (f"MATLAB 5.0 MAT-file, Platform: flexhinf, Created on: "
            f"{time.strftime('%a %b %d %H:%M:%S %Y', time.gmtime())}").encode("ascii")
    parts = [text.ljust(116, b" ")[:116] + b"\0" * 8 + struct.pack("<H", 0x0100) + b"IM"]
    for name, value in variables.items():
        if not (isinstance(name, str) and _NAME_RE.match(name)):
            raise ArgumentError(f"{name!r} is not a MATLAB variable name (a letter, then "
                                f"letters, digits or _; at most 63 characters)")
        el = _matrix(name, value)
        if compress:
            z = zlib.compress(el)
            el = struct.pack("<II", _MI_COMPRESSED, len(z)) + z
        parts.append(el)
    return b"".join(parts)
