"""``flexhinf design --export-*``: a bad export folder or prefix is refused before the
design (exit 2, the message names the value and the rule), and nothing is written."""

import pytest

from flexhinf.cli import main


@pytest.mark.parametrize("extra, match", [
    (["--export-c", "{file}"], "--export-c '.*afile' exists and is not a directory"),
    (["--export-m", "{dir}", "--prefix", "_ctl"], "MATLAB function name must start with a"),
    (["--export-py", "{dir}", "--prefix", "import"], "Python keyword"),
    (["--export-c", "{dir}", "--prefix", "a-b"], "prefix: must be a C identifier"),
])
def test_bad_export_refused_before_the_design(tmp_path, capsys, extra, match):
    import re

    f = tmp_path / "afile"
    f.write_text("x")
    out = tmp_path / "c.json"
    args = [a.format(file=f, dir=tmp_path / "code") for a in extra]
    assert main(["design", "--kind", "linear", "--modes", "1", "--out", str(out),
                 *args]) == 2
    err = capsys.readouterr().err
    assert re.search(match, err), err
    assert not out.exists() and not (tmp_path / "code").exists()
