"""Issue 9, findings 2, 6 (files), 8 and 9 (HJI specs): specs are data, files are checked
from their headers before allocation, and every malformed input is a SpecError that names
the value and what is allowed."""

from __future__ import annotations

import io
import math
import resource
import struct
import time
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import sympy as sp

from flexhinf.exceptions import ArgumentError, SpecError
from flexhinf.hji import solve_hji
from flexhinf.hji.spec import (
    MAX_DEPTH,
    from_sympy,
    load_spec,
    parse_expression,
)
from flexhinf.hji.spec_files import MAX_ARRAY_ELEMENTS

SRC = Path(__file__).resolve().parents[2] / "src" / "flexhinf"
x, u, w = sp.symbols("x u w", real=True)
SYMS = {"x": x, "u": u, "w": w}


# ------------------------------------------------------------------ finding 2: no eval
PAYLOAD = "__import__('pathlib').Path({path!r}).write_text('pwned')"


@pytest.mark.parametrize("where", ["f", "h"])
def test_from_sympy_never_evaluates_a_string(tmp_path, where):
    """A string that sympify would execute (it calls eval) is parsed by the safe parser:
    rejected, and the file it would create does not exist."""
    target = tmp_path / "pwned.txt"
    payload = PAYLOAD.format(path=str(target))
    # sanity of the payload: sympy.sympify really would run it (checked in a sandbox-free
    # way: the parser of sympy accepts it as a call); we only check the file stays absent
    f = [payload] if where == "f" else [u - x]
    h = [payload] if where == "h" else [x]
    with pytest.raises(SpecError, match="not allowed|dunder"):
        from_sympy([x], [u], [w], f, h)
    assert not target.exists()


def test_from_sympy_strings_go_through_the_safe_parser():
    # the same expression as a string and as SymPy give the same problem: u* = -(sqrt 2 - 1) x
    # for f = u - x... reference: the scalar LQR x' = -x + u, q = x^2, r = 1 gives
    # P = sqrt(2) - 1 (Riccati -2P - P^2 + 1 = 0, analytic), u* = -P x.
    for f in (["u - x"], [u - x]):
        res = solve_hji(from_sympy([x], [u], [], f, ["x"]), gamma=None, order=1)
        coef = res.control_map().coefficients
        assert coef[np.nonzero(coef)][0] == pytest.approx(-(np.sqrt(2) - 1), rel=1e-10)


def test_from_sympy_rejects_non_symbols_and_non_expressions():
    with pytest.raises(SpecError, match=r"states\[0\] must be a SymPy Symbol"):
        from_sympy(["x"], [u], [], [u], [x])
    with pytest.raises(SpecError, match=r"f\[0\]: expected a SymPy expression"):
        from_sympy([x], [u], [], [object()], [x])


def test_no_sympify_on_strings_in_the_package():
    """grep: sympify / parse_expr are not used in the package except on a SymPy expression
    built in code (models/symbolic.py's tip expression)."""
    hits = []
    for p in SRC.rglob("*.py"):
        for i, line in enumerate(p.read_text().splitlines(), 1):
            code = line.split("#")[0]
            if ("sympify(" in code or "parse_expr(" in code) and not code.strip().startswith(
                    ("``", '"', "'")):
                hits.append(f"{p.relative_to(SRC)}:{i}: {line.strip()}")
    assert all(h.startswith("models/symbolic.py") and "sympify(tip_e)" in h
               for h in hits), hits


def test_taylor_from_sympy_refuses_strings(tmp_path):
    from flexhinf.series.sympy_bridge import UnsupportedExpressionError, taylor_from_sympy

    target = tmp_path / "pwned.txt"
    with pytest.raises(UnsupportedExpressionError, match="parse_expression"):
        taylor_from_sympy([PAYLOAD.format(path=str(target))], [x], 2)
    assert not target.exists()


# ------------------------------------------------------------ findings 8/9: expressions
def test_flat_sum_is_not_deep_nesting():
    """250 terms of one sum are one level, not 250 (finding 9)."""
    e = parse_expression("+".join(["x"] * 250), SYMS)
    assert e == 250 * x  # exact SymPy arithmetic
    e = parse_expression("*".join(["x"] * 250) + "/x", SYMS)
    assert e == x**249
    e = parse_expression(" - ".join(["x"] * 5), SYMS)
    assert e == -3 * x


def test_long_unary_minus_chain_is_a_clean_error():
    """A 20,000-long chain of unary minus: CPython's parser would raise MemoryError."""
    with pytest.raises(SpecError, match="consecutive signs.*deeper than"):
        parse_expression("-" * 19_990 + "x", SYMS)
    with pytest.raises(SpecError, match="longer than 20000"):
        parse_expression("-" * 20_000 + "x", SYMS)
    with pytest.raises(SpecError, match="nested parentheses"):
        parse_expression("(" * 5000 + "x" + ")" * 5000, SYMS)
    # an even chain within the limit is fine: (-1)^190 x = x
    assert parse_expression("-" * (MAX_DEPTH - 10) + "x", SYMS) == x


def test_deep_nesting_message_names_the_limit():
    with pytest.raises(SpecError, match=f"nesting deeper than {MAX_DEPTH} levels"):
        parse_expression("sin(" * 250 + "x" + ")" * 250, SYMS)


# --------------------------------------------------------------- findings 8/9: TOML
BASE = 'states = ["x"]\ncontrols = ["u"]\ndisturbances = ["w"]\nf = ["u + atan(x)*w - x"]\n' \
       'h = ["x"]\n'


def _toml(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("extra,match", [
    ("control_weight = [1.0, 2.0]", r"control_weight has 2 value\(s\) but there are 1"),
    ('control_weight = ["a"]', r"control_weight must be a positive finite number.*\['a'\]"),
    ("control_weight = inf", r"control_weight.*non-finite inf"),
    ("control_weight = -1.0", r"control_weight must be a positive"),
    ("control_weight = [[1.0, 2.0]]", r"control_weight has shape \(1, 2\); it must be"),
])
def test_control_weight_errors(tmp_path, extra, match):
    p = _toml(tmp_path, BASE + extra + "\n")
    with pytest.raises(SpecError, match=match):
        load_spec(p)


def test_control_weight_inf_is_not_called_unstabilizable(tmp_path):
    p = _toml(tmp_path, BASE + "control_weight = inf\n")
    with pytest.raises(SpecError) as exc:
        load_spec(p)
    assert "stabiliz" not in str(exc.value)


def test_empty_controls(tmp_path):
    p = _toml(tmp_path, BASE.replace('controls = ["u"]', "controls = []")
              .replace("u + ", ""))
    with pytest.raises(SpecError, match="'controls' is empty; at least one control"):
        load_spec(p)


def test_unreadable_and_odd_spec_files(tmp_path, monkeypatch):
    with pytest.raises(SpecError, match="does not exist"):
        load_spec(tmp_path / "nope.toml")
    d = tmp_path / "dir.toml"
    d.mkdir()
    with pytest.raises(SpecError, match="is a directory, not a file"):
        load_spec(d)
    p = _toml(tmp_path, BASE)
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'states = ["x"]\n# \xff\n')
    with pytest.raises(SpecError, match=r"not a UTF-8 text file \(byte 0xff at offset 17\)"):
        load_spec(bad)

    def denied(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", denied)
    with pytest.raises(SpecError, match="cannot read spec file .*Permission denied"):
        load_spec(p)


def test_deeply_nested_toml_is_a_clean_error(tmp_path):
    p = _toml(tmp_path, "f = " + "[" * 50_000 + "]" * 50_000 + "\n")
    with pytest.raises(SpecError, match="invalid TOML"):
        load_spec(p)


# ----------------------------------------------------------- finding 8: Kronecker files
def test_empty_matrices_in_mat(tmp_path):
    a = tmp_path / "a00.mat"
    scipy.io.savemat(a, {"A": np.zeros((0, 0)), "B": np.zeros((0, 0))})
    with pytest.raises(SpecError, match=r"A is empty \(shape \(0, 0\)\); at least one state"):
        load_spec(a)
    b = tmp_path / "b0.mat"
    scipy.io.savemat(b, {"A": -np.eye(2), "B": np.zeros((2, 0))})
    with pytest.raises(SpecError, match=r"B has no columns \(shape \(2, 0\)\)"):
        load_spec(b)


def test_mat_non_numeric_variable(tmp_path):
    p = tmp_path / "cell.mat"
    scipy.io.savemat(p, {"A": -np.eye(1), "B": np.ones((1, 1)), "F2": np.array(["ab"])})
    with pytest.raises(SpecError, match="F2 is a MATLAB char"):
        load_spec(p)


def test_truncated_npz(tmp_path):
    good = tmp_path / "ok.npz"
    np.savez(good, A=-np.eye(2), B=np.ones((2, 1)))
    data = good.read_bytes()
    for cut in (len(data) // 2, len(data) - 10, 30):
        p = tmp_path / f"trunc{cut}.npz"
        p.write_bytes(data[:cut])
        with pytest.raises(SpecError, match="cannot read .npz file"):
            load_spec(p)


def test_npz_with_pickled_object_array_is_refused(tmp_path):
    p = tmp_path / "obj.npz"
    np.savez(p, A=-np.eye(1), B=np.array([object()], dtype=object))
    with pytest.raises(SpecError, match="B must be a numeric array, got dtype object"):
        load_spec(p)


def _zip(path: Path, members: list[tuple[str, bytes, int, int, int]]) -> None:
    """Write a zip file by hand: members are (name, data, crc32, uncompressed size,
    method 0 stored / 8 deflated); format of PKWARE APPNOTE 4.3.7 / 4.3.12 / 4.3.16."""
    out, central = bytearray(), bytearray()
    for name, data, crc, usize, method in members:
        nm = name.encode()
        off = len(out)
        out += struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, method, 0, 0x21, crc,
                           len(data), usize, len(nm), 0) + nm + data
        central += struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, method, 0, 0x21,
                               crc, len(data), usize, len(nm), 0, 0, 0, 0, 0, off) + nm
    cd_off = len(out)
    out += central + struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(members), len(members),
                                 len(central), cd_off, 0)
    path.write_bytes(bytes(out))


def _bomb(path: Path, shape: tuple[int, ...]) -> None:
    """A valid .npz whose member F2 really holds ``shape`` float64 zeros, deflated: a few MB
    on disk for GBs declared.  The deflate stream is built from one compressed chunk
    repeated (after a full flush the compressor's output for the same input repeats)."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": shape})
    head = header.getvalue()
    chunk = bytes(2**24)
    nchunks = math.prod(shape) * 8 // len(chunk)
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = c.compress(head) + c.flush(zlib.Z_FULL_FLUSH)
    block = c.compress(chunk) + c.flush(zlib.Z_FULL_FLUSH)
    again = c.compress(chunk) + c.flush(zlib.Z_FULL_FLUSH)
    assert again == block
    data = first + block * nchunks + c.flush()
    crc = _crc32_combine(zlib.crc32(head), _crc32_zeros(nchunks * len(chunk)),
                         nchunks * len(chunk))
    a = _npy(-np.eye(1))
    _zip(path, [("A.npy", a, zlib.crc32(a), len(a), 0),
                ("F2.npy", data, crc, len(head) + nchunks * len(chunk), 8)])
    assert zlib.decompressobj(-15).decompress(data[:4096], 4096)[:len(head)] == head


def _gf2_times(mat: list[int], vec: int) -> int:
    out, i = 0, 0
    while vec:
        if vec & 1:
            out ^= mat[i]
        vec >>= 1
        i += 1
    return out


def _crc32_combine(crc1: int, crc2: int, len2: int) -> int:
    """CRC-32 of A + B from crc(A), crc(B) and len(B): zlib's crc32_combine (zlib 1.2.x
    crc32.c, GF(2) matrix powers of the one-zero-bit operator), which Python does not
    expose; checked against zlib.crc32 in test_crc32_combine."""
    odd = [0xEDB88320] + [1 << k for k in range(31)]
    even = [_gf2_times(odd, v) for v in odd]
    odd = [_gf2_times(even, v) for v in even]
    while len2:
        even = [_gf2_times(odd, v) for v in odd]
        if len2 & 1:
            crc1 = _gf2_times(even, crc1)
        len2 >>= 1
        if not len2:
            break
        odd = [_gf2_times(even, v) for v in even]
        if len2 & 1:
            crc1 = _gf2_times(odd, crc1)
        len2 >>= 1
    return crc1 ^ crc2


def _crc32_zeros(n: int) -> int:
    """CRC-32 of n zero bytes (n a power of 2 times 16) by doubling."""
    size, crc = 16, zlib.crc32(bytes(16))
    while size < n:
        crc, size = _crc32_combine(crc, crc, size), 2 * size
    assert size == n
    return crc


def test_crc32_combine():
    a, b = b"flexhinf", bytes(4096)
    assert _crc32_combine(zlib.crc32(a), zlib.crc32(b), len(b)) == zlib.crc32(a + b)
    assert _crc32_zeros(2**16) == zlib.crc32(bytes(2**16))


def _npy(a: np.ndarray) -> bytes:
    b = io.BytesIO()
    np.save(b, a)
    return b.getvalue()


def test_npz_bomb_is_refused_from_its_header(tmp_path):
    """A ~2 MB .npz declaring a 2 GiB array is refused quickly with bounded memory:
    the shape is read from the .npy header of the member before any data."""
    p = tmp_path / "bomb.npz"
    _bomb(p, (2**14, 2**14))  # 2^28 float64 = 2 GiB
    assert p.stat().st_size < 4 * 2**20
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    t0 = time.perf_counter()
    with pytest.raises(SpecError, match=rf"F2 declares shape \(16384, 16384\) \(268435456 "
                                        rf"elements\); at most {MAX_ARRAY_ELEMENTS}"):
        load_spec(p)
    assert time.perf_counter() - t0 < 2.0
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    assert rss1 - rss0 < 200 * 1024  # far below the 2 GiB declared


def test_npz_header_larger_than_member_is_refused(tmp_path):
    """A header that declares more data than the member holds is refused before reading."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (1000, 1000)})
    p = tmp_path / "short.npz"
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("A.npy", _npy(-np.eye(1)))
        zf.writestr("B.npy", header.getvalue() + bytes(80))
    with pytest.raises(SpecError, match="B declares 8000000 bytes of data but the member "
                                        "holds"):
        load_spec(p)


def _mat_element(name: str, dims: tuple[int, ...], data: bytes) -> bytes:
    """An uncompressed miMATRIX of class double written by hand from the MAT-File Format
    (MathWorks, matfile_format.pdf, "Level 5 MAT-File Format"): array flags (miUINT32),
    dimensions (miINT32), name (miINT8), real part (miDOUBLE), each padded to 8 bytes."""
    def el(t: int, b: bytes) -> bytes:
        return struct.pack("<II", t, len(b)) + b + bytes(-len(b) % 8)
    body = (el(6, struct.pack("<II", 6, 0)) + el(5, struct.pack(f"<{len(dims)}i", *dims))
            + el(1, name.encode()) + el(9, data))
    return struct.pack("<II", 14, len(body)) + body


def _mat_file(*elements: bytes) -> bytes:
    return b"MATLAB 5.0 MAT-file".ljust(116) + bytes(8) + struct.pack("<H", 0x0100) + b"IM" \
        + b"".join(elements)


@pytest.mark.parametrize("compressed", [False, True])
def test_mat_declared_shape_checked_before_loading(tmp_path, monkeypatch, compressed):
    """The declared shapes (headers) are checked against the cap before any data is read:
    B declares (1, 2**25) and holds 8 bytes; the reader's data pass must not run."""
    import flexhinf.matv5

    b = _mat_element("B", (1, 2**25), bytes(8))
    if compressed:
        z = zlib.compress(b)
        b = struct.pack("<II", 15, len(z)) + z
    p = tmp_path / "big.mat"
    p.write_bytes(_mat_file(_mat_element("A", (1, 1), struct.pack("<d", -1.0)), b))

    def never(*a, **k):
        raise AssertionError("the data must not be read")

    monkeypatch.setattr(flexhinf.matv5, "read_variables", never)
    with pytest.raises(SpecError, match=r"B declares shape \(1, 33554432\)"):
        load_spec(p)


# -------------------------------------------------------------- findings 8/9: solver
def test_order_limits():
    p = from_sympy([x], [u], [], [u - x], [x])
    for order in (126, 127, 1000):
        with pytest.raises(ArgumentError, match=r"order: must be in 1\.\.125") as exc:
            solve_hji(p, gamma=None, order=order)
        assert "analytic" not in str(exc.value)


def test_huge_gamma_is_a_clear_error():
    p = from_sympy([x], [u], [w], [u + w - x], [x])
    with pytest.raises(ArgumentError, match="gamma: must be inf or at most 1e"):
        solve_hji(p, gamma=1e300, order=2)


def test_npz_duplicate_member_is_refused(tmp_path):
    p = tmp_path / "dup.npz"
    with pytest.warns(UserWarning, match="Duplicate name"):
        with zipfile.ZipFile(p, "w") as zf:
            zf.writestr("A.npy", _npy(-np.eye(1)))
            zf.writestr("A.npy", _npy(-np.eye(2)))
    with pytest.raises(SpecError, match="'A' appears more than once"):
        load_spec(p)


def test_mat_cap_with_real_listing(tmp_path, monkeypatch):
    """The real listing path: with the per-array cap lowered to 10 elements a (2, 6) B is
    refused by name and declared shape (the cap is read at call time)."""
    import flexhinf.hji.spec_files as spec_files

    p = tmp_path / "k.mat"
    scipy.io.savemat(p, {"A": -np.eye(2), "B": np.ones((2, 6))})
    assert load_spec(p).m == 6  # within the default caps
    monkeypatch.setattr(spec_files, "MAX_ARRAY_ELEMENTS", 10)
    with pytest.raises(SpecError, match=r"B declares shape \(2, 6\) \(12 elements\); at most 10"):
        load_spec(p)
