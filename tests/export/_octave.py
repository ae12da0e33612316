"""Run generated MATLAB code in GNU Octave (one Octave process per call).

The Octave tests must not pass unnoticed where Octave is expected: with the environment
variable ``FLEXHINF_REQUIRE_OCTAVE=1`` (set by ``.ci/run``) a missing ``octave-cli`` is a
test failure; without it the tests are skipped (users without Octave).
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REQUIRE = "FLEXHINF_REQUIRE_OCTAVE"


def octave_executable() -> str:
    """``octave-cli`` (or ``octave``) on PATH; fail or skip when there is none (above)."""
    exe = shutil.which("octave-cli") or shutil.which("octave")
    if exe is None:
        if os.environ.get(REQUIRE) == "1":
            pytest.fail(f"{REQUIRE}=1 but neither octave-cli nor octave is on PATH")
        pytest.skip(f"GNU Octave is not installed (set {REQUIRE}=1 to make this a failure)")
    return exe


def run_octave(exe: str, folder: Path, script: str, timeout: float = 300.0) -> str:
    """Run ``script`` (Octave code) with ``folder`` on the path and as the working folder;
    returns stdout; a failing script fails the test with Octave's error output."""
    f = folder / "flexhinf_octave_test_script.m"
    f.write_text(script)
    r = subprocess.run([exe, "--norc", "--quiet", "--no-window-system", f.name],
                       cwd=folder, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"octave failed ({r.returncode}):\n{r.stdout[-2000:]}\n" \
                              f"{r.stderr[-3000:]}"
    return r.stdout
