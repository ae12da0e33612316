"""Issue 13 items 2-3: solution files (monomial / Kronecker) and MATLAB-style spec files."""

import json
from functools import reduce

import numpy as np
import pytest
import scipy.io
import scipy.linalg

from flexhinf.cli import main
from flexhinf.exceptions import ArgumentError, OutputPathError, SpecError
from flexhinf.hji import from_kronecker, load_spec, solve_hji
from flexhinf.hji.kron_spec import load_kronecker_file
from flexhinf.hji.solution_files import check_output_path, write_solution


def _problem_arrays(seed=1, n=3, m=2, r=1):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) - 3 * np.eye(n)
    F2 = 0.2 * rng.standard_normal((n, n**2))
    F3 = 0.1 * rng.standard_normal((n, n**3))
    B = rng.standard_normal((n, m))
    K = 0.3 * rng.standard_normal((n, r))
    M = rng.standard_normal((n, n))
    return dict(A=A, F2=F2, F3=F3, B=B, K=K, Q=M @ M.T + np.eye(n), R=np.diag([1.0, 2.0]))


@pytest.fixture(scope="module")
def solved():
    a = _problem_arrays()
    prob = from_kronecker(a["A"], [a["F2"], a["F3"]], a["B"], Q=a["Q"], R=a["R"], K=a["K"])
    return a, solve_hji(prob, gamma=5.0, order=3)


def _read(path):
    s = path.suffix
    if s == ".npz":
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    if s == ".mat":
        return {k: v for k, v in scipy.io.loadmat(path).items() if not k.startswith("__")}
    return json.loads(path.read_text())


def _scalar(v):
    return float(np.ravel(np.asarray(v, dtype=float))[0])


def _monomial_eval(E, C, X):
    """Plain NumPy: sum_j C[j] prod_i x_i^E[j, i] (independent of flexhinf.series)."""
    E = np.atleast_2d(np.asarray(E, dtype=float))
    C = np.asarray(C, dtype=float)
    C = C.reshape(E.shape[0], -1)
    mons = np.prod(X[:, None, :] ** E[None, :, :], axis=2)  # (N, terms)
    return mons @ C


def _kron_power(x, k):
    """x^(k) with plain np.kron, as a MATLAB user writes kron(x, kron(x, ...))."""
    return reduce(np.kron, [x] * k)


def _rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".json"])
def test_monomial_file_round_trip(solved, tmp_path, suffix):
    _, res = solved
    p = write_solution(tmp_path / f"sol{suffix}", res, convention="monomial")
    d = _read(p)
    X = np.random.default_rng(7).uniform(-0.5, 0.5, (20, 3))
    V = _monomial_eval(d["value_exponents"], d["value_coefficients"], X)[:, 0]
    U = _monomial_eval(d["control_exponents"], d["control_coefficients"], X)
    W = _monomial_eval(d["disturbance_exponents"], d["disturbance_coefficients"], X)
    # reference: the solver's own V, u*, w* at the same points
    assert _rel(V, res.V(X)) < 1e-12
    assert _rel(U, res.u_batch(X)) < 1e-12
    assert _rel(W, res.disturbance_map().batch(X)) < 1e-12
    assert _scalar(d["order"]) == 3 and _scalar(d["gamma"]) == 5.0
    names = [str(np.ravel(s)[0]) if isinstance(s, np.ndarray) else str(s)
             for s in np.ravel(d["state_names"])]  # .mat: a cell array of char
    assert names == list(res.state_names)
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left behind


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".json"])
def test_kronecker_file_evaluated_with_plain_kron(solved, tmp_path, suffix):
    _, res = solved
    p = write_solution(tmp_path / f"sol{suffix}", res, convention="kronecker")
    d = _read(p)
    n, m = 3, 2
    vks = sorted(int(k[1:]) for k in d if k[0] == "v" and k[1:].isdigit())
    uks = sorted(int(k[1:]) for k in d if k[0] == "u" and k[1:].isdigit())
    assert vks == [2, 3, 4] and uks == [1, 2, 3]
    for k in vks:
        assert np.shape(d[f"v{k}"]) == (1, n**k)
    for k in uks:
        assert np.shape(d[f"u{k}"]) == (m, n**k)
    f = _scalar(d["value_factor"])
    X = np.random.default_rng(8).uniform(-0.5, 0.5, (15, n))
    V = [f * sum((np.asarray(d[f"v{k}"]) @ _kron_power(x, k)).item() for k in vks) for x in X]
    U = [sum(np.asarray(d[f"u{k}"]) @ _kron_power(x, k) for k in uks) for x in X]
    W = [sum(np.asarray(d[f"w{k}"]) @ _kron_power(x, k) for k in uks) for x in X]
    assert _rel(V, res.V(X)) < 1e-12
    assert _rel(U, res.u_batch(X)) < 1e-12
    assert _rel(W, res.disturbance_map().batch(X)) < 1e-12


def _mat(tmp_path, name, **arrs):
    p = tmp_path / name
    if p.suffix == ".mat":
        scipy.io.savemat(p, arrs)
    else:
        np.savez(p, **arrs)
    return p


def test_quadratic_part_matches_scipy_care_in_both_conventions(tmp_path):
    """v2 = vec(P), u1 = -R^-1 B'P with P of the CARE A'P + PA - PBR^-1B'P + Q = 0
    (scipy.linalg.solve_continuous_are): PPR's v{2} = V2(:) and K{1} (ppr.m header), and
    flexhinf's V2 = x'Px for the cost x'Qx + u'Ru."""
    a = _problem_arrays(seed=3)
    P = scipy.linalg.solve_continuous_are(a["A"], a["B"], a["Q"], a["R"])
    spec = _mat(tmp_path, "s.mat", A=a["A"], F2=a["F2"], B=a["B"], Q=a["Q"], R=a["R"])
    for conv, scale in (("flexhinf", 1.0), ("ppr", 0.5)):
        out = tmp_path / f"{conv}.mat"
        pts = tmp_path / "x.json"
        x = np.array([0.01, -0.02, 0.015])
        pts.write_text(json.dumps([x.tolist()]))
        assert main(["hji", str(spec), "--order", "1", "--spec-convention", conv, "--output",
                     str(out), "--convention", "kronecker", "--format", "json", "--eval",
                     str(pts)]) == 0
        d = _read(out)
        assert _rel(d["v2"], P.reshape(1, -1)) < 1e-9
        assert _rel(d["u1"], -np.linalg.solve(a["R"], a["B"].T @ P)) < 1e-9
        assert _scalar(d["value_factor"]) == scale


def test_cli_eval_and_output_in_ppr_convention(tmp_path, capsys):
    """PPR's own inputs (Q as Q(:), scalar r, N2 for F2) give flexhinf's problem; V is
    halved (PPR's cost 1/2 int x'Qx + u'Ru), u is the same."""
    a = _problem_arrays(seed=4, m=2, r=1)
    n = 3
    ours = _mat(tmp_path, "ours.npz", A=a["A"], F2=a["F2"], B=a["B"], Q=a["Q"],
                R=2.0 * np.eye(2))
    ppr = _mat(tmp_path, "ppr.mat", A=a["A"], N2=a["F2"], B=a["B"],
               Q=a["Q"].reshape(-1, 1, order="F"), R=np.array([[2.0]]), f=np.zeros(3))
    pts = tmp_path / "p.json"
    X = np.random.default_rng(2).uniform(-0.3, 0.3, (4, n))
    pts.write_text(json.dumps(X.tolist()))
    base = ["--order", "3", "--format", "json", "--eval", str(pts)]
    assert main(["hji", str(ours), *base]) == 0
    d0 = json.loads(capsys.readouterr().out)
    assert main(["hji", str(ppr), *base, "--spec-convention", "ppr"]) == 0
    cap = capsys.readouterr()
    d1 = json.loads(cap.out)
    assert "ignored variable(s) of the spec file: f" in cap.err
    assert d1["value_scale"] == 0.5 and d1["spec_convention"] == "ppr"
    assert np.allclose(d1["eval"]["value"], 0.5 * np.array(d0["eval"]["value"]), rtol=1e-12)
    assert np.allclose(d1["eval"]["control"], d0["eval"]["control"], rtol=1e-12)
    # without --spec-convention ppr the Q(:) vector is refused with a hint
    with pytest.raises(SpecError,
                       match=r"Q must be a symmetric 3 x 3 matrix.*--spec-convention ppr"):
        load_spec(ppr, variables={"F2": "N2"})


def test_variables_picked_by_name_and_mapping(tmp_path, capsys):
    a = _problem_arrays(seed=5)
    ref = solve_hji(from_kronecker(a["A"], [a["F2"]], a["B"]), gamma=None, order=2)
    for suffix in (".mat", ".npz"):
        p = _mat(tmp_path, "ws" + suffix, Amat=a["A"], F2=a["F2"], Bu=a["B"],
                 t=np.linspace(0, 1, 5), label=np.arange(3), A=np.eye(7))
        spec = load_kronecker_file(p, variables={"A": "Amat", "B": "Bu"})
        assert spec.ignored == ("A", "label", "t")
        assert spec.variables == {"A": "Amat", "B": "Bu", "F2": "F2"}
        res = solve_hji(spec.problem, gamma=None, order=2)
        assert np.allclose(res.value.block(3), ref.value.block(3), rtol=1e-12, atol=1e-14)
        with pytest.raises(SpecError, match=r"--var A=Amatrix: the file has no variable "
                                            r"'Amatrix' \(it holds A, Amat, Bu, F2"):
            load_kronecker_file(p, variables={"A": "Amatrix", "B": "Bu"})
        with pytest.raises(SpecError, match="missing required variable 'B' .*--var B=NAME"):
            load_kronecker_file(p, variables={"A": "Amat"})
    with pytest.raises(ArgumentError, match="'Z' is not a variable of a Kronecker spec"):
        load_kronecker_file(p, variables={"Z": "Amat"})
    # the CLI: --var, the note on stderr
    assert main(["hji", str(p), "--order", "1", "--var", "A=Amat", "--var", "B=Bu",
                 "--format", "json"]) == 0
    cap = capsys.readouterr()
    assert "ignored variable(s) of the spec file: A, label, t" in cap.err
    assert json.loads(cap.out)["notes"][0].startswith("ignored variable(s)")
    for bad, msg in ((["--var", "A"], "expected NAME=OTHER"),
                     (["--var", "A=Amat", "--var", "A=Bu"], "A is mapped twice")):
        assert main(["hji", str(p), "--order", "1", *bad]) == 2
        assert msg in capsys.readouterr().err


def test_toml_spec_refuses_var_and_ppr(tmp_path):
    t = tmp_path / "s.toml"
    t.write_text('states = ["x"]\ncontrols = ["u"]\nf = ["u - x"]\nh = ["x"]\n')
    with pytest.raises(ArgumentError, match="--var renames variables of .mat / .npz"):
        load_spec(t, variables={"A": "x"})
    with pytest.raises(ArgumentError, match="applies to .mat / .npz"):
        load_spec(t, convention="ppr")


def test_cell_arrays_transposed_shapes_and_non_finite(tmp_path):
    n = 3
    A, B = -np.eye(n), np.ones((n, 2))
    cell = np.empty((1, 2), dtype=object)
    cell[0, 0], cell[0, 1] = A, np.zeros((n, n * n))
    # an unneeded cell array (PPR's f) is ignored; a needed one is refused with its shape
    p = _mat(tmp_path, "c.mat", A=A, B=B, f=cell)
    assert load_kronecker_file(p).ignored == ("f",)
    p = _mat(tmp_path, "c2.mat", A=A, B=B, F2=cell)
    with pytest.raises(SpecError, match=r"F2 is a MATLAB cell; expected a real numeric "
                                        r"matrix of shape \(3, 9\); save each coefficient"):
        load_spec(p)
    p = _mat(tmp_path, "c3.mat", f=cell, g=cell)
    with pytest.raises(SpecError, match=r"missing required variable 'A' .*PPR's cell arrays"):
        load_spec(p)
    with pytest.raises(SpecError, match=r"A \(file variable 'f'\) is a MATLAB cell; expected "
                                        r"a real numeric matrix of shape \(n, n\)"):
        load_spec(p, variables={"A": "f", "B": "g"})
    for suffix in (".mat", ".npz"):
        with pytest.raises(SpecError, match=r"B must have 3 rows .*shape \(3, m\), got shape "
                                            r"\(2, 3\); it looks stored transposed"):
            load_spec(_mat(tmp_path, "t" + suffix, A=A, B=B.T))
        with pytest.raises(SpecError, match=r"F2 must have shape \(3, 9\) .*got \(9, 3\); it "
                                            r"looks stored transposed"):
            load_spec(_mat(tmp_path, "t" + suffix, A=A, B=B, F2=np.zeros((9, 3))))
        with pytest.raises(SpecError, match=r"F3 must have shape \(3, 27\)"):
            load_spec(_mat(tmp_path, "t" + suffix, A=A, B=B, F2=np.zeros((3, 9)),
                           F3=np.zeros((3, 9))))
        bad = np.zeros((n, n * n))
        bad[1, 4] = np.nan
        with pytest.raises(SpecError, match=r"F2 has non-finite entries \(first at index "
                                            r"\(1, 4\)"):
            load_spec(_mat(tmp_path, "t" + suffix, A=A, B=B, F2=bad))
        with pytest.raises(SpecError, match=r"A has non-finite entries"):
            load_spec(_mat(tmp_path, "t" + suffix, A=np.diag([1.0, np.inf, 1.0]), B=B))


def test_ppr_terms_outside_the_problem_class_are_refused(tmp_path):
    p = _mat(tmp_path, "g.mat", A=-np.eye(2), B=np.ones((2, 1)), G1=np.zeros((2, 2)))
    with pytest.raises(SpecError, match="G1: PPR's bilinear input terms"):
        load_spec(p, convention="ppr")
    assert load_kronecker_file(p).ignored == ("G1",)  # not a name of flexhinf's convention
    p = _mat(tmp_path, "n.mat", A=-np.eye(2), B=np.ones((2, 1)), F2=np.zeros((2, 4)),
             N2=np.zeros((2, 4)))
    with pytest.raises(SpecError, match="both N2 and F2 given"):
        load_spec(p, convention="ppr")


def test_output_paths(solved, tmp_path, capsys):
    _, res = solved
    with pytest.raises(OutputPathError, match="is a directory"):
        write_solution(tmp_path, res)
    with pytest.raises(OutputPathError, match="the folder .*nowhere does not exist"):
        check_output_path(tmp_path / "nowhere" / "s.npz")
    with pytest.raises(OutputPathError, match="unknown file type '.txt'"):
        check_output_path(tmp_path / "s.txt")
    (tmp_path / "afile").write_text("x")
    with pytest.raises(OutputPathError, match="is not a folder"):
        check_output_path(tmp_path / "afile" / "s.npz")
    spec = _mat(tmp_path, "s.npz", A=-np.eye(2), B=np.ones((2, 1)))
    for argv, msg in ((["--output", str(tmp_path)], "is a directory"),
                      (["--output", str(tmp_path / "no" / "x.mat")], "does not exist"),
                      (["--export-c", str(tmp_path / "afile")], "exists and is not a folder")):
        assert main(["hji", str(spec), "--order", "1", *argv]) == 2
        assert msg in capsys.readouterr().err
    # an existing output file is replaced atomically
    out = tmp_path / "o.json"
    out.write_text("old")
    assert main(["hji", str(spec), "--order", "1", "--output", str(out)]) == 0
    assert json.loads(out.read_text())["format"] == "flexhinf-hji-solution/1"


def test_unneeded_npz_member_is_never_unpickled(tmp_path, monkeypatch):
    """An extra pickled member is ignored without being read (nothing unpickled)."""
    p = tmp_path / "extra.npz"
    np.savez(p, A=-np.eye(2), B=np.ones((2, 1)), junk=np.array([object()], dtype=object))
    import pickle

    def never(*a, **k):
        raise AssertionError("nothing may be unpickled")

    monkeypatch.setattr(pickle, "load", never)
    monkeypatch.setattr(pickle, "loads", never)
    spec = load_kronecker_file(p)
    assert spec.ignored == ("junk",) and spec.problem.n == 2


def test_monomial_output_of_a_ppr_spec_is_ppr_value(tmp_path):
    """Monomial files hold V in the spec's convention: for a PPR spec, 1/2 flexhinf's V
    (PPR's cost 1/2 int x'Qx + u'Ru, ppr.m header), u unchanged."""
    a = _problem_arrays(seed=6)
    spec = _mat(tmp_path, "s.npz", A=a["A"], F2=a["F2"], B=a["B"], Q=a["Q"], R=a["R"])
    for conv in ("flexhinf", "ppr"):
        assert main(["hji", str(spec), "--order", "2", "--spec-convention", conv,
                     "--output", str(tmp_path / f"{conv}.npz")]) == 0
    d0, d1 = _read(tmp_path / "flexhinf.npz"), _read(tmp_path / "ppr.npz")
    assert np.array_equal(d0["value_exponents"], d1["value_exponents"])
    assert np.allclose(d1["value_coefficients"], 0.5 * d0["value_coefficients"], rtol=1e-14)
    assert np.allclose(d1["control_coefficients"], d0["control_coefficients"], rtol=1e-14)
    assert _scalar(d1["value_scale"]) == 0.5


def test_qqr_names_in_the_default_convention_are_refused_with_the_var_hint(tmp_path):
    """A QQR workspace (N2 for F2; its cost has no 1/2, docs/hji.md 4.2) read without --var
    would be solved without its quadratic drift term: refused, naming the mapping."""
    a = _problem_arrays(seed=7)
    p = _mat(tmp_path, "qqr.mat", A=a["A"], B=a["B"], N2=a["F2"], Q=a["Q"], R=a["R"])
    with pytest.raises(SpecError, match=r"'N2' looks like QQR's N\{2\}.*--var F2=N2"):
        load_kronecker_file(p)
    # with the mapping: the same problem as F2 given directly (from_kronecker, no file)
    spec = load_kronecker_file(p, variables={"F2": "N2"})
    ref = solve_hji(from_kronecker(a["A"], [a["F2"]], a["B"], Q=a["Q"], R=a["R"]),
                    gamma=None, order=2)
    res = solve_hji(spec.problem, gamma=None, order=2)
    assert np.allclose(res.value.block(3), ref.value.block(3), rtol=1e-12, atol=1e-14)
    # an Nk beside its Fk is just another ignored variable
    p2 = _mat(tmp_path, "both.mat", A=a["A"], B=a["B"], F2=a["F2"], N2=a["F2"])
    assert load_kronecker_file(p2).ignored == ("N2",)
