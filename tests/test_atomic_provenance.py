"""The one atomic writer (flexhinf.atomic) and the one version record (flexhinf.provenance)."""

import os
from importlib import metadata

import pytest

from flexhinf.atomic import atomic_path, file_mode, write_atomic
from flexhinf.provenance import NUMERIC_PACKAGES, versions


def test_write_atomic_replaces_and_sets_the_open_mode(tmp_path):
    p = tmp_path / "sub" / "f.txt"
    write_atomic(p, "a")
    write_atomic(p, b"b")
    assert p.read_bytes() == b"b"
    assert p.stat().st_mode & 0o777 == file_mode()
    assert sorted(x.name for x in p.parent.iterdir()) == ["f.txt"]  # no temporary left


def test_atomic_path_publishes_on_success_only(tmp_path):
    p = tmp_path / "anim.gif"
    p.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_path(p, suffix=".gif") as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".gif"
        tmp.write_bytes(b"half")
        raise RuntimeError("writer failed")
    assert p.read_bytes() == b"old"  # the target is left as it was
    assert sorted(x.name for x in tmp_path.iterdir()) == ["anim.gif"]
    with atomic_path(p) as tmp:
        tmp.write_bytes(b"new")
    assert p.read_bytes() == b"new"
    assert os.stat(p).st_mode & 0o777 == file_mode()


def test_versions_record_the_installed_distributions():
    v = versions()
    assert v["flexhinf"] and v["python"]
    for name in NUMERIC_PACKAGES:  # reference: importlib.metadata, read independently
        try:
            want = metadata.version(name)
        except metadata.PackageNotFoundError:
            want = "not installed"
        assert v[name] == want
    v["numpy"] = "changed"
    assert versions()["numpy"] != "changed"  # a fresh dict each call
