"""flexhinf.matv5: the MAT-file level-5 reader / writer against scipy.io and the format spec.

Reference values: ``scipy.io.loadmat`` / ``whosmat`` / ``savemat`` (an independent
implementation of the format: files written by SciPy are read by ours with the values
``loadmat`` gives, and ours are read back by ``loadmat``); byte layouts written by hand from
MathWorks' "MAT-File Format" (matfile_format.pdf, chapter 1) with ``struct``, whose values
are the numbers packed.  The values must agree bit for bit (``np.array_equal`` on the raw
values, NaN positions included).
"""

from __future__ import annotations

import io
import os
import struct
import subprocess
import sys
import tracemalloc
import zlib
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from flexhinf import matv5
from flexhinf.exceptions import ArgumentError, InputError, MatFileError

ROOT = Path(__file__).resolve().parents[1]
NUMERIC = ["float64", "float32", "int8", "uint8", "int16", "uint16", "int32", "uint32",
           "int64", "uint64"]


def _save(d: dict, **kw) -> bytes:
    buf = io.BytesIO()
    scipy.io.savemat(buf, d, **kw)
    return buf.getvalue()


def _load(raw: bytes, **kw) -> dict:
    return {k: v for k, v in scipy.io.loadmat(io.BytesIO(raw), **kw).items()
            if not k.startswith("__")}


def _same(ours, ref) -> None:
    """ours (matv5) equals ref (scipy.io.loadmat, chars_as_strings): values bit for bit."""
    if isinstance(ours, str):
        assert ref.dtype.kind == "U" and "".join(ref.reshape(-1)) == ours
    elif ours.dtype == object:
        assert ours.shape == ref.shape
        for a, b in zip(ours.reshape(-1), ref.reshape(-1), strict=True):
            _same(a, b)
    else:
        assert ours.shape == ref.shape, (ours.shape, ref.shape)
        assert ours.flags.c_contiguous and ours.dtype.isnative
        assert np.array_equal(ours, ref, equal_nan=ours.dtype.kind in "fc")
        if ours.dtype.kind in "fc":  # bit for bit, signed zeros and NaN payloads included
            assert ours.tobytes() == np.ascontiguousarray(ref, ours.dtype).tobytes()


def _workspace() -> dict:
    rng = np.random.default_rng(7)
    cell = np.empty((2, 2), dtype=object)
    cell[0, 0], cell[1, 0], cell[0, 1] = "ab", np.arange(6.0).reshape(2, 3), np.int8([[-3]])
    inner = np.empty((1, 1), dtype=object)
    inner[0, 0] = np.array([[1.5, -2.0]])
    cell[1, 1] = inner
    d = {f"a_{t}": (rng.standard_normal((3, 4)) * 100).astype(t) for t in NUMERIC}
    d.update(c128=np.array([[1 + 2j, -3.5j], [0.25, 4]]), c64=np.complex64([1 - 1j, 2]),
             L=np.array([[True, False, True]]), s="hello", m=np.array(["ab", "cd", "ef"]),
             e=np.zeros((0, 3)), e0=np.zeros((0, 0)), es="", cell=cell, st={"x": 1.0},
             nd=np.arange(24.0).reshape(2, 3, 4), nd5=rng.standard_normal((2, 1, 3, 1, 2)),
             big=np.uint64(2**63 + 5), i64=np.int64(-2**62 - 3), uni="Gr\u00fc\u00dfe \u03b3",
             special=np.array([np.inf, -np.inf, np.nan, -0.0, 5e-324, 1.7976931348623157e308]),
             ints_as_double=np.array([[1.0, 2.0, 255.0]]))
    return d


@pytest.mark.filterwarnings("ignore::numpy.exceptions.ComplexWarning")  # loadmat(mat_dtype)
@pytest.mark.parametrize("compress", [False, True])
@pytest.mark.parametrize("oned_as", ["row", "column"])
def test_scipy_written_files_read_as_loadmat(compress, oned_as):
    raw = _save(_workspace(), do_compression=compress, oned_as=oned_as)
    ref, ref_dt = _load(raw), _load(raw, mat_dtype=True)
    ours = matv5.read_variables(raw)
    assert set(ours) == set(ref)
    for k, v in ours.items():
        if isinstance(v, matv5.NotLoaded):
            assert k == "st" and v == matv5.NotLoaded("struct", (1, 1))
            continue
        _same(v, ref[k])
        if isinstance(v, np.ndarray) and v.dtype != object and v.dtype.kind != "c":
            assert v.dtype == ref_dt[k].dtype  # the class's dtype (loadmat mat_dtype=True)
    assert ours["L"].dtype == bool and ours["c64"].dtype == np.complex64
    # the listing: whosmat's names, classes, shapes (whosmat drops a char's last dimension)
    listing = matv5.list_variables(raw)
    who = scipy.io.whosmat(io.BytesIO(raw))
    assert [(v.name, v.mclass) for v in listing] == [(n, c) for n, _, c in who]
    for v, (_, shape, cls) in zip(listing, who, strict=True):
        assert (v.shape[:-1] if cls == "char" else v.shape) == tuple(shape)
    assert {v.name for v in listing if v.complex} == {"c128", "c64"}


def test_only_wanted_names_are_loaded():
    raw = _save(_workspace(), do_compression=True)
    ours = matv5.read_variables(raw, ["a_float64", "s", "missing"])
    assert set(ours) == {"a_float64", "s"}
    _same(ours["a_float64"], _load(raw)["a_float64"])


# the dtypes savemat writes with their own class (float16 / bool are converted by it)
_DTYPES = st.sampled_from(NUMERIC + ["complex128", "complex64", "bool"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), dtype=_DTYPES, compress=st.booleans(),
       shape=hnp.array_shapes(min_dims=2, max_dims=4, min_side=0, max_side=4))
def test_property_random_arrays_equal_loadmat(data, dtype, compress, shape):
    arr = data.draw(hnp.arrays(np.dtype(dtype), shape))
    raw = _save({"x": arr, "y": arr.T.copy()}, do_compression=compress)
    ref = _load(raw)
    ours = matv5.read_variables(raw)
    for k in ("x", "y"):
        _same(ours[k], ref[k])


# ------------------------------------------------------------- hand-written byte layouts
def _el(bo: str, t: int, payload: bytes) -> bytes:
    return struct.pack(bo + "II", t, len(payload)) + payload + bytes(-len(payload) % 8)


def _small(bo: str, t: int, payload: bytes) -> bytes:
    return struct.pack(bo + "HH", *((len(payload), t) if bo == ">" else (t, len(payload)))) \
        + payload.ljust(4, b"\0")


def _matrix(bo: str, cls: int, dims, name: bytes, *data: bytes, flags: int = 0) -> bytes:
    body = (_el(bo, 6, struct.pack(bo + "II", cls | flags, 0))
            + _el(bo, 5, struct.pack(f"{bo}{len(dims)}i", *dims)) + _small(bo, 1, name)
            + b"".join(data))
    return struct.pack(bo + "II", 14, len(body)) + body


def _file(bo: str, *elements: bytes, version: int = 0x0100) -> bytes:
    ind = b"MI" if bo == ">" else b"IM"
    return (b"MATLAB 5.0 MAT-file, hand-written".ljust(116) + bytes(8)
            + struct.pack(bo + "H", version) + ind + b"".join(elements))


def _zel(bo: str, element: bytes) -> bytes:
    z = zlib.compress(element)
    return struct.pack(bo + "II", 15, len(z)) + z


@pytest.mark.parametrize("bo", ["<", ">"])
def test_hand_written_files_both_byte_orders(bo):
    """Both byte orders of the spec: a double stored as miINT16 (MATLAB's compact storage),
    a complex single, a char in miUTF16 and a cell; values are the numbers packed, and
    scipy.io.loadmat reads the same file to the same values."""
    vals = [-3, 7, 300, 0, -32768, 12]  # column-major 2 x 3
    a = _matrix(bo, 6, (2, 3), b"A", _el(bo, 3, struct.pack(f"{bo}6h", *vals)))
    z = _matrix(bo, 7, (1, 2), b"Z", _el(bo, 7, struct.pack(bo + "2f", 1.5, -2)),
                _el(bo, 7, struct.pack(bo + "2f", 0.25, 8)), flags=0x800)
    s = _matrix(bo, 4, (1, 3), b"s", _el(bo, 17, "h\u00e9y".encode(
        "utf-16-be" if bo == ">" else "utf-16-le")))
    inner = _matrix(bo, 6, (1, 1), b"", _small(bo, 2, bytes([5])))
    c = _matrix(bo, 1, (1, 2), b"c", inner, struct.pack(bo + "II", 14, 0))
    raw = _file(bo, a, _zel(bo, z), s, c)
    ours = matv5.read_variables(raw)
    assert ours["A"].dtype == np.float64
    assert np.array_equal(ours["A"], np.array(vals, float).reshape(2, 3, order="F"))
    assert ours["Z"].dtype == np.complex64
    assert np.array_equal(ours["Z"], np.complex64([[1.5 + 0.25j, -2 + 8j]]))
    assert ours["s"] == "h\u00e9y"
    assert np.array_equal(ours["c"][0, 0], [[5.0]]) and ours["c"][0, 1].shape == (0, 0)
    ref = _load(raw)
    for k in ("A", "Z", "s"):
        _same(ours[k], ref[k])
    assert [v.name for v in matv5.list_variables(raw)] == ["A", "Z", "s", "c"]


# ------------------------------------------------------------------------------- writer
@pytest.mark.parametrize("compress", [False, True])
def test_writer_read_back_by_loadmat(compress):
    d = {"x": np.arange(6.0).reshape(2, 3), "nd": np.arange(24.0).reshape(2, 3, 4),
         "v": np.array([1.0, -2.5]), "g": np.inf, "k": 3, "e": np.zeros((2, 0)),
         "i16": np.int16([[-7, 9]]), "u64": np.uint64([2**64 - 1]), "b": np.array([True, False]),
         "f32": np.float32([[0.1]]), "t": "hi there", "es": "", "names": ["x1", "theta_2"],
         "none": [], "meta": '{"a": [1, 2]}'}
    raw = matv5.write_mat(d, compress=compress)
    ref = _load(raw)
    assert np.array_equal(ref["x"], d["x"]) and np.array_equal(ref["nd"], d["nd"])
    assert np.array_equal(ref["v"], [[1.0, -2.5]])  # 1-D as a row (savemat's oned_as="row")
    assert ref["g"].shape == (1, 1) and ref["g"][0, 0] == np.inf
    assert ref["e"].shape == (2, 0) and ref["i16"].dtype == np.int16
    assert ref["u64"][0, 0] == 2**64 - 1 and ref["f32"].dtype == np.float32
    assert _load(raw, mat_dtype=True)["b"].dtype == bool
    assert str(ref["t"][0]) == "hi there" and str(ref["meta"][0]) == d["meta"]
    assert ref["es"].size == 0
    assert [str(c[0]) for c in ref["names"].reshape(-1)] == ["x1", "theta_2"]
    assert ref["names"].shape == (1, 2) and ref["none"].shape == (1, 0)
    who = {n: c for n, _, c in scipy.io.whosmat(io.BytesIO(raw))}
    assert who["names"] == "cell" and who["b"] == "logical" and who["t"] == "char"
    back = matv5.read_variables(raw)  # and by ours
    assert back["t"] == "hi there" and list(back["names"].reshape(-1)) == d["names"]


def test_writer_refuses_what_it_cannot_write():
    for name in ("1x", "_a", "a-b", "a" * 64, ""):
        with pytest.raises(ArgumentError, match="is not a MATLAB variable name"):
            matv5.write_mat({name: 1.0})
    for value in (np.array([1j]), np.array(["a"]), {"a": 1}, [1, "a"], np.array([None])):
        with pytest.raises(ArgumentError, match="cannot be written to a MAT-file"):
            matv5.write_mat({"x": value})


# ---------------------------------------------------------------------------- bad input
GOOD = _save({"A": np.arange(6.0).reshape(2, 3), "B": np.ones((2, 1))})
GOODZ = _save({"A": np.arange(6.0).reshape(2, 3), "B": np.ones((2, 1))}, do_compression=True)


def _raises(raw: bytes, match: str, **kw) -> None:
    for f in (matv5.read_variables, matv5.list_variables):
        with pytest.raises(MatFileError, match=match):
            f(raw, **kw)


def test_error_class_is_an_input_error():
    assert issubclass(MatFileError, InputError) and MatFileError.exit_status == 2


@pytest.mark.parametrize("raw", [GOOD, GOODZ])
def test_truncated_files(raw):
    _raises(raw[:100], "truncated: 100 bytes, a MAT-file header has 128")
    for cut in (132, 140, 150, len(raw) - 9, len(raw) - 3):
        _raises(raw[:cut], "truncated")


def test_bad_tags_and_sizes():
    a = _matrix("<", 6, (1, 2), b"A", _el("<", 9, struct.pack("<2d", 1, 2)))
    # unknown top-level element type
    _raises(_file("<", _el("<", 99, bytes(8))), "unexpected top-level element of type 99")
    # a byte count beyond the file
    _raises(_file("<", struct.pack("<II", 14, 10**6) + bytes(16)),
            r"declares 1000000 bytes, 16 are left")
    # a small data element that declares more than 4 bytes
    bad = a.replace(_small("<", 1, b"A"), struct.pack("<HH", 1, 6) + b"A\0\0\0")
    _raises(_file("<", bad), "bad small data element tag")
    # unknown numeric storage type and class
    with pytest.raises(MatFileError, match="unknown numeric storage type 11"):
        matv5.read_variables(_file("<", _matrix("<", 6, (1, 1), b"A", _el("<", 11, bytes(8)))))
    _raises(_file("<", _matrix("<", 40, (1, 1), b"A")), "unknown array class 40")
    # data that does not hold the declared elements
    with pytest.raises(MatFileError, match=r"A: the dimensions declare 3 elements but the data "
                                           r"\(miDOUBLE\) holds 16 bytes"):
        matv5.read_variables(_file("<", _matrix("<", 6, (1, 3), b"A",
                                                _el("<", 9, bytes(16)))))
    _raises(_file("<", _matrix("<", 6, (1, -2), b"A")), r"negative dimension in \(1, -2\)")
    _raises(_file("<", _matrix("<", 6, (3,), b"A")), "bad dimensions")
    with pytest.raises(MatFileError, match="'A' appears more than once"):
        matv5.read_variables(_file("<", a, a))
    with pytest.raises(MatFileError, match=r"s: the dimensions \(1, 4\) declare 4 characters, "
                                           r"the data holds 2"):
        matv5.read_variables(_file("<", _matrix("<", 4, (1, 4), b"s", _small("<", 16, b"ab"))))
    with pytest.raises(MatFileError, match="char data is not valid text"):
        matv5.read_variables(_file("<", _matrix("<", 4, (1, 1), b"s", _small("<", 16,
                                                                             b"\xff"))))


def test_caps_checked_before_allocation():
    """A file of a few hundred bytes that declares (or inflates to) hundreds of MB is refused
    before the memory is allocated (peak traced memory far below the declared size)."""
    huge = _matrix("<", 6, (1, 2**27), b"B", _el("<", 9, bytes(8)))
    with pytest.raises(MatFileError, match=r"B declares shape \(1, 134217728\) \(134217728 "
                                           r"elements\); at most 1000"):
        matv5.read_variables(_file("<", huge), max_elements=1000)
    # the total over variables and cell elements: 3 arrays of 400 elements, 1000 allowed
    raw = _file("<", *[_matrix("<", 6, (20, 20), name, _el("<", 2, bytes(400)))
                       for name in (b"x", b"y", b"z")])
    assert len(matv5.read_variables(raw, max_total_elements=1200)) == 3
    with pytest.raises(MatFileError, match="z: the arrays read declare more than 1000 "
                                           "elements in all"):
        matv5.read_variables(raw, max_total_elements=1000)
    cell = _matrix("<", 1, (1, 3), b"c", *[_matrix("<", 6, (20, 20), b"",
                                                     _el("<", 2, bytes(400)))] * 3)
    with pytest.raises(MatFileError, match="more than 1000 elements in all"):
        matv5.read_variables(_file("<", cell), max_total_elements=1000)
    # a zip bomb: 64 MiB of zeros declared honestly by the inner miMATRIX tag
    n = 64 * 2**20
    head = _matrix("<", 6, (1, n // 8), b"B")[8:]
    z = zlib.compressobj()
    comp = z.compress(struct.pack("<II", 14, len(head) + 8 + n) + head
                      + struct.pack("<II", 9, n))
    for _ in range(n // 2**20):
        comp += z.compress(bytes(2**20))
    comp += z.flush()
    raw = _file("<", struct.pack("<II", 15, len(comp)) + comp)
    assert len(raw) < 100_000
    tracemalloc.start()
    try:
        _raises(raw, r"declares \d+ bytes; at most 1048576 are read", max_bytes=2**20)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2**20, peak
    assert matv5.read_variables(raw, max_bytes=2**27)["B"].shape == (1, n // 8)  # honest
    # nesting depth of cells
    el = _matrix("<", 6, (1, 1), b"", _small("<", 2, b"\x01"))
    for _ in range(matv5.MAX_DEPTH):
        el = _matrix("<", 1, (1, 1), b"", el)
    with pytest.raises(MatFileError, match=f"nested more than {matv5.MAX_DEPTH} deep"):
        matv5.read_variables(_file("<", _matrix("<", 1, (1, 1), b"c", el)))


def test_long_headers_and_many_dimensions():
    """A compressed variable whose header is longer than the first bytes inflated to read it
    (a 5000-character name) is still listed and read; more than 64 dimensions (NumPy's
    limit) is a clean error."""
    long = _matrix("<", 6, (1, 1), b"", _el("<", 9, struct.pack("<d", 2.5)))
    name = b"v" * 5000
    long = long.replace(_small("<", 1, b""), _el("<", 1, name), 1)
    long = struct.pack("<II", 14, len(long) - 8 + 0) + long[8:]
    raw = _file("<", _zel("<", long))
    assert [v.name for v in matv5.list_variables(raw)] == [name.decode()]
    assert matv5.read_variables(raw)[name.decode()].tolist() == [[2.5]]
    with pytest.raises(MatFileError, match="are too large for an array"):
        matv5.read_variables(_file("<", _matrix("<", 6, (0, 2**31 - 1, 2**31 - 1), b"A",
                                                _el("<", 9, b""))))
    many = _matrix("<", 6, (1,) * 65, b"A", _el("<", 9, struct.pack("<d", 1.0)))
    assert matv5.list_variables(_file("<", many))[0].shape == (1,) * 65
    with pytest.raises(MatFileError, match="A has 65 dimensions; NumPy arrays have at most 64"):
        matv5.read_variables(_file("<", _zel("<", many)))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(which=st.sampled_from(["plain", "compressed"]), data=st.data())
def test_mutated_files_end_in_a_clean_outcome(which, data):
    """Random byte edits and truncations of real files (scipy-written workspace, both
    storage forms): a value or a MatFileError, never another exception."""
    raw = bytearray(_WS[which])
    for _ in range(data.draw(st.integers(1, 6))):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(raw)))
    for f in (matv5.list_variables, matv5.read_variables):
        try:
            f(bytes(raw[:cut] if data.draw(st.booleans()) else raw))
        except MatFileError:
            pass


_WS = {"plain": _save(_workspace()),
       "compressed": _save(_workspace(),
                           do_compression=True)}


def test_corrupt_compressed_stream():
    body = GOODZ[136:]
    _raises(GOODZ[:136] + bytes(len(body)), "corrupt compressed element at byte 128")
    inner = zlib.compress(_el("<", 9, bytes(8)))
    _raises(_file("<", struct.pack("<II", 15, len(inner)) + inner),
            "holds type 9, expected miMATRIX")


def test_other_levels_are_refused_with_how_to_save(tmp_path):
    v4 = io.BytesIO()
    scipy.io.savemat(v4, {"A": np.eye(2)}, format="4")
    _raises(v4.getvalue(), r"level 4 \(MATLAB v4\).*save\(\.\.\., '-v7'\)")
    h5 = _file("<", version=0x0200).replace(b"MATLAB 5.0", b"MATLAB 7.3").ljust(512, b"\0") \
        + b"\x89HDF\r\n\x1a\n" + bytes(64)
    _raises(h5, r"v7\.3 \(HDF5\) is not read: save it with save\(\.\.\., '-v7'\)")
    _raises(_file("<", version=0x0300), "MAT-file version 0x0300, expected 0x0100")
    _raises(b"MATLAB".ljust(126) + b"XX", "not a MAT-file .endian indicator")
    with pytest.raises(MatFileError, match="cannot read"):
        matv5.read_variables(tmp_path / "missing.mat")


def test_mat_spec_does_not_import_scipy_io(tmp_path):
    """A whole `flexhinf hji SPEC.mat` process reads the spec without scipy.io (whose import
    pulls in scipy.sparse: neither is imported); the spec is written by scipy.io.savemat."""
    spec = tmp_path / "s.mat"
    scipy.io.savemat(spec, {"A": -np.eye(2), "F2": np.zeros((2, 4)), "B": np.ones((2, 1)),
                            "junk": {"a": 1}}, do_compression=True)
    code = ("import sys; from flexhinf.cli import main; "
            f"rc = main(['hji', {str(spec)!r}, '--order', '2', '--format', 'json']); "
            "print('SCIPY_IO', any(m in sys.modules for m in ('scipy.io', 'scipy.sparse')), "
            "rc)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
                       timeout=300)
    assert "SCIPY_IO False 0" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]
    assert '"status"' in r.stdout
