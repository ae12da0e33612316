"""tools/compare_claims.py: the before/after check of a refactoring (issue 14) finds every
changed field of every claim and nothing else (synthetic claims.json files)."""

import importlib.util
import json
from pathlib import Path

import pytest

TOOL = Path(__file__).resolve().parents[1] / "tools" / "compare_claims.py"


@pytest.fixture(scope="module")
def cc():
    spec = importlib.util.spec_from_file_location("compare_claims", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _write(folder: Path, claims):
    folder.mkdir()
    (folder / "claims.json").write_text(json.dumps({"meta": {}, "claims": claims}))
    return folder


A = [{"id": "ch5.x", "chapter": "ch5", "measured": 3.6, "holds": True, "how": "h"},
     {"id": "ch7.y", "chapter": "ch7", "measured": "a", "holds": None, "how": "h"}]


def test_identical_folders_exit_0(cc, tmp_path, capsys):
    a, b = _write(tmp_path / "a", A), _write(tmp_path / "b", json.loads(json.dumps(A)))
    assert cc.main([str(a), str(b)]) == 0
    assert "identical: 2 claims" in capsys.readouterr().out


def test_every_changed_field_is_listed(cc, tmp_path, capsys):
    B = json.loads(json.dumps(A))
    B[0]["measured"] = 3.6000000000000001e0 + 1e-15  # a changed last digit
    B[1]["holds"] = False
    B[1]["how"] = "h2"
    a, b = _write(tmp_path / "a", A), _write(tmp_path / "b", B)
    assert cc.main([str(a), str(b)]) == 1
    out = capsys.readouterr().out
    assert "3 difference(s)" in out
    for what in ("ch5.x.measured", "ch7.y.holds", "ch7.y.how"):
        assert what in out


def test_missing_claims_and_subset(cc, tmp_path):
    a = _write(tmp_path / "a", A)
    b = _write(tmp_path / "b", A[:1])
    assert cc.differences(cc.load_claims(a), cc.load_claims(b)) == ["ch7.y: only in A"]
    # --subset: B ran ch5 only, so ch7 is not compared
    assert cc.differences(cc.load_claims(a), cc.load_claims(b), subset=True) == []


def test_unreadable_folder_exit_2(cc, tmp_path):
    a = _write(tmp_path / "a", A)
    assert cc.main([str(a), str(tmp_path / "missing")]) == 2


def test_subset_skips_figure_links_of_chapters_not_run(cc, tmp_path):
    a = tmp_path / "a"
    a.mkdir()
    claims = [{"id": "ch6.x", "chapter": "ch6", "figure": "figF.png", "holds": True},
              {"id": "ch6.y", "chapter": "ch6", "figure": "fig6.png", "holds": True}]
    (a / "claims.json").write_text(json.dumps({"claims": claims, "chapters": {
        "ch6": {"figures": [{"name": "fig6"}]}, "freq": {"figures": [{"name": "figF"}]}}}))
    b_claims = [dict(c, figure=None) for c in claims]
    b = _write(tmp_path / "b", b_claims)
    # figF is made by the freq chapter, which B did not run; fig6 by ch6, which it did
    diff = cc.differences(cc.load_claims(a), cc.load_claims(b), subset=True,
                          producers=cc.figure_chapters(a))
    assert diff == ['ch6.y.figure: A = "fig6.png" | B = null']
