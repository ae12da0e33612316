"""load_results reads claims.json back strictly: a claim without its text fields is refused
(found by the type check: ``Claim(id=None, how=None)`` was built and failed later)."""

import json

import pytest

from flexhinf.experiments.base import ChapterResult, Claim
from flexhinf.report.render import load_results, write_outputs


def _write(tmp_path):
    res = ChapterResult(chapter="chx", title="Chapter X", claims=[
        Claim(id="chx.a", thesis="a = 1 (Table 9.9)", measured=1.0, unit="rad", holds=True,
              how="by construction")], figures=[])
    write_outputs([res], tmp_path, {"version": "t", "mode": "fast"})
    return json.loads((tmp_path / "claims.json").read_text())


def test_round_trip_keeps_every_field(tmp_path):
    _write(tmp_path)
    (res,), _ = load_results(tmp_path)
    (c,) = res.claims
    assert (c.id, c.thesis, c.measured, c.unit, c.holds, c.how, c.figure) == (
        "chx.a", "a = 1 (Table 9.9)", 1.0, "rad", True, "by construction", None)


@pytest.mark.parametrize("field", ["id", "thesis", "unit", "how"])
def test_a_claim_without_a_text_field_is_refused(tmp_path, field):
    data = _write(tmp_path)
    del data["claims"][0][field]
    (tmp_path / "claims.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match=f"'{field}'"):
        load_results(tmp_path)
