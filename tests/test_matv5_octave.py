"""flexhinf.matv5 against GNU Octave: Octave's `save -v7` / `save -v6` files (a workspace with
structs, strings and cells beside the matrices) read by ours with the values Octave prints
(``%.17g``: exact for doubles) and ``scipy.io.loadmat`` reads; our files ``load``ed by
Octave with the classes, sizes and values we wrote.

Skipped without Octave unless ``FLEXHINF_REQUIRE_OCTAVE=1`` (then a failure; see
``tests/export/_octave.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from flexhinf import matv5
from flexhinf.exceptions import MatFileError
from tests.export._octave import octave_executable, run_octave

WORKSPACE = r"""
A = [1 2.5; -3 4e-300]; I8 = int8([-5 7]); U16 = uint16(magic(3)); L = [true false; false true];
s = 'hello'; st.x = 1; st.y = 'q'; c = {1, 'two', [3 4]}; Z = zeros(0,3); C = [1+2i, 3-4i];
N = reshape(1:24, 2, 3, 4) / 7; sg = single(pi); r = 1:5; e = []; big = 2^40; neg = -7;
I64 = int64(-9007199254740993); SP = sparse([1 0; 0 2]);
"""
NUMERIC = ["A", "I8", "U16", "L", "Z", "C", "N", "sg", "r", "e", "big", "neg", "I64"]
DUMP = r"""
function dump(name, v)
  printf("%s|%s|%s|", name, class(v), sprintf("%d ", size(v)));
  if isnumeric(v) && !isreal(v)
    printf("%.17g ", real(v(:))); printf("|"); printf("%.17g ", imag(v(:)));
  elseif isinteger(v)
    printf("%d ", v(:));
  else
    printf("%.17g ", double(v(:)));
  end
  printf("\n");
end
"""


def _parse(out: str) -> dict[str, tuple[str, tuple[int, ...], list[str]]]:
    rows = {}
    for line in out.splitlines():
        if line.count("|") >= 3:
            name, cls, size, *vals = line.split("|")
            rows[name] = (cls, tuple(int(t) for t in size.split()), vals)
    return rows


def _check_against_octave(ours, row) -> None:
    cls, size, vals = row
    assert ours.shape == size
    flat = ours.reshape(-1, order="F")
    if ours.dtype.kind == "c":
        assert np.array_equal(flat.real, [float(t) for t in vals[0].split()])
        assert np.array_equal(flat.imag, [float(t) for t in vals[1].split()])
    elif ours.dtype.kind in "iu":
        assert [int(t) for t in vals[0].split()] == flat.tolist()
    else:
        assert np.array_equal(flat.astype(float), [float(t) for t in vals[0].split()])
    expect = {"double": "f8", "single": "f4", "logical": "?"}.get(cls, cls)
    if ours.dtype.kind == "c":  # complex double / single
        expect = {"f8": "c16", "f4": "c8"}[expect]
    assert ours.dtype == np.dtype(expect)


@pytest.fixture(scope="module")
def octave_files(tmp_path_factory):
    exe = octave_executable()
    d = tmp_path_factory.mktemp("octave_mat")
    dumps = "".join(f'dump("{k}", {k});\n' for k in NUMERIC)
    out = run_octave(exe, d, DUMP.replace("function", "1;\nfunction", 1) + WORKSPACE
                     + "save('-v7', 'w7.mat'); save('-v6', 'w6.mat'); save('-v4', 'w4.mat', "
                     "'A');\n" + dumps + "S2 = ['ab';'cd']; save('-v7', 's2.mat', 'S2');"
                     "save('-v6', 's2v6.mat', 'S2');\n")
    return exe, d, _parse(out)


@pytest.mark.parametrize("name", ["w7.mat", "w6.mat"])
def test_octave_workspace_read_as_octave_prints(octave_files, name):
    _, d, printed = octave_files
    p = d / name
    ours = matv5.read_variables(p)
    ref = {k: v for k, v in scipy.io.loadmat(p).items() if not k.startswith("__")}
    for k in NUMERIC:
        _check_against_octave(ours[k], printed[k])
        assert np.array_equal(ours[k], ref[k]) and ours[k].shape == ref[k].shape
    assert ours["s"] == "hello"
    assert isinstance(ours["st"], matv5.NotLoaded) and ours["st"].mclass == "struct"
    c = ours["c"]
    assert c.shape == (1, 3) and c[0, 1] == "two"
    assert np.array_equal(c[0, 0], [[1.0]]) and np.array_equal(c[0, 2], [[3.0, 4.0]])
    classes = {v.name: v.mclass for v in matv5.list_variables(p)}
    assert classes["st"] == "struct" and classes["c"] == "cell" and classes["L"] == "logical"
    assert classes["s"] == "char"
    # sparse matrices: recognised by class, never parsed (Octave cannot save function
    # handles to MAT-files)
    assert isinstance(ours["SP"], matv5.NotLoaded) and ours["SP"].mclass == "sparse"
    # the names and classes scipy.io.whosmat reads from the same file
    assert {k: c for k, _, c in scipy.io.whosmat(p)} == classes


def test_octave_char_matrix_and_v4(octave_files):
    """Octave 7.3's `save -v6` of a short char matrix declares 4 bytes more than it writes
    (scipy.io.loadmat refuses that file too): a clean MatFileError, while the same matrix in a
    compressed `-v7` file (complete zlib stream) is read.  Level 4 is refused."""
    _, d, _ = octave_files
    s2 = matv5.read_variables(d / "s2.mat")["S2"]
    assert s2.tolist() == ["ab", "cd"]
    assert s2.tolist() == scipy.io.loadmat(d / "s2.mat")["S2"].tolist()
    raw = (d / "s2v6.mat").read_bytes()
    if raw[132:136] == b"\x34\x00\x00\x00":  # the over-declared element (52 bytes of 48)
        with pytest.raises(MatFileError, match="truncated"):
            matv5.read_variables(raw)
    else:  # a fixed Octave writes a correct file
        assert matv5.read_variables(raw)["S2"].tolist() == ["ab", "cd"]
    with pytest.raises(MatFileError, match=r"level 4 \(MATLAB v4\)"):
        matv5.list_variables(d / "w4.mat")


@pytest.mark.parametrize("compress", [True, False])
def test_octave_loads_our_files(octave_files, tmp_path, compress):
    exe, _, _ = octave_files
    rng = np.random.default_rng(3)
    d = {"x": rng.standard_normal((3, 4)), "nd": rng.standard_normal((2, 3, 2)),
         "g": np.inf, "k": np.int32([[-4, 5]]), "b": np.array([[True, False]]),
         "e": np.zeros((2, 0)), "t": "a string", "names": ["x1", "theta_2", ""]}
    (tmp_path / "ours.mat").write_bytes(matv5.write_mat(d, compress=compress))
    out = run_octave(exe, tmp_path, DUMP.replace("function", "1;\nfunction", 1)
                     + "S = load('ours.mat');\n"
                     + "".join(f'dump("{k}", S.{k});\n' for k in ("x", "nd", "g", "k", "b", "e"))
                     + 'printf("t=[%s] %s\\n", S.t, class(S.t));\n'
                     + 'printf("names=%s %s [%s]\\n", class(S.names), sprintf("%d ", '
                       'size(S.names)), strjoin(S.names, ","));\n')
    printed = _parse(out)
    for k in ("x", "nd", "k", "b", "e"):
        _check_against_octave(np.asarray(d[k]), printed[k])
    assert printed["g"][0] == "double" and printed["g"][2][0].strip() == "Inf"
    assert "t=[a string] char" in out
    assert "names=cell 1 3  [x1,theta_2,]" in out


def test_octave_workspace_spec_solves_as_the_npz_spec(octave_files, tmp_path):
    """End to end: a spec saved from an Octave workspace (`save -v7`, with PPR's cell array
    f, a struct and a string beside the matrices) gives `flexhinf hji` the same solution,
    bit for bit, as the same matrices computed by NumPy and saved as .npz."""
    from flexhinf.cli import main

    exe, _, _ = octave_files
    run_octave(exe, tmp_path, "A = -eye(3) + magic(3)/20; F2 = reshape(1:27, 3, 9)/64; "
                              "B = [1; 0; 2]/4; f = {A, F2}; opts.tol = 1e-9; "
                              "name = 'demo'; save('-v7', 'spec.mat');\n")
    magic3 = np.array([[8.0, 1, 6], [3, 5, 7], [4, 9, 2]])
    np.savez(tmp_path / "spec.npz", A=-np.eye(3) + magic3 / 20,
             F2=np.arange(1.0, 28).reshape(3, 9, order="F") / 64, B=np.array([[1.0], [0], [2]]) / 4)
    outs = {}
    for suffix in (".mat", ".npz"):
        out = tmp_path / f"sol{suffix}.npz"
        assert main(["hji", str(tmp_path / f"spec{suffix}"), "--order", "3", "--output",
                     str(out), "--format", "json"]) == 0
        outs[suffix] = np.load(out, allow_pickle=False)
    for k in ("value_exponents", "value_coefficients", "control_exponents",
              "control_coefficients"):
        assert np.array_equal(outs[".mat"][k], outs[".npz"][k]), k
