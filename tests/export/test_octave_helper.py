"""The Octave tests fail (not skip) without Octave when FLEXHINF_REQUIRE_OCTAVE=1."""

import pytest

from tests.export import _octave


def test_missing_octave_fails_when_required(monkeypatch):
    monkeypatch.setattr(_octave.shutil, "which", lambda name: None)
    monkeypatch.setenv(_octave.REQUIRE, "1")
    with pytest.raises(pytest.fail.Exception, match="FLEXHINF_REQUIRE_OCTAVE=1"):
        _octave.octave_executable()
    monkeypatch.delenv(_octave.REQUIRE)
    with pytest.raises(pytest.skip.Exception, match="not installed"):
        _octave.octave_executable()
