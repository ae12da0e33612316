"""Compare the claims of two ``flexhinf reproduce`` output folders field by field.

Usage::

    python tools/compare_claims.py DIR_A DIR_B [--subset]

Reads ``DIR_A/claims.json`` and ``DIR_B/claims.json`` and compares every claim (matched by
its ``id``) on every field it carries (``holds``, ``measured``, ``thesis``, ``how``,
``unit``, ``figure``, ``chapter``, ...).  Values are compared exactly (floats by their JSON
text, so a changed last digit is a difference).  ``--subset`` restricts the comparison to
the chapters present in DIR_B (for a ``reproduce --only CH`` run against a full one; a
``figure`` link to a figure made by a chapter DIR_B did not run is then not compared, since
a report links only the figures of its run); without it a claim present on one side only is
a difference.

Exit status 0 when identical, 1 when any difference is found (each one listed), 2 on a
usage error (missing or unreadable claims.json).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def _read(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / "claims.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SystemExit(f"compare_claims: cannot read {path}: {exc}") from None
    if not isinstance(data, dict):
        raise SystemExit(f"compare_claims: {path} is not a claims.json (not a JSON object)")
    return data


def figure_chapters(folder: str | Path) -> dict[str, str]:
    """Figure / media name -> the chapter that makes it (the ``chapters`` record)."""
    out: dict[str, str] = {}
    for ch, rec in (_read(folder).get("chapters") or {}).items():
        for f in list(rec.get("figures", [])) + list(rec.get("media", [])):
            out[str(f.get("name"))] = ch
    return out


def load_claims(folder: str | Path) -> dict[str, dict[str, Any]]:
    """The claims of ``folder/claims.json`` by id (a duplicate id is an error)."""
    path = Path(folder) / "claims.json"
    data = _read(folder)
    out: dict[str, dict[str, Any]] = {}
    for c in data.get("claims", []):
        cid = str(c.get("id"))
        if cid in out:
            raise SystemExit(f"compare_claims: duplicate claim id {cid!r} in {path}")
        out[cid] = c
    return out


def _text(v: Any) -> str:
    return json.dumps(v, sort_keys=True)


def differences(a: dict[str, dict[str, Any]], b: dict[str, dict[str, Any]], *,
                subset: bool = False, producers: dict[str, str] | None = None) -> list[str]:
    """Human-readable differences between two claim maps (empty when identical).

    With ``subset``, only the chapters present in ``b`` are compared, and a claim's
    ``figure`` that ``b`` could not resolve because the figure is made by a chapter ``b``
    did not run (``producers``: figure name -> chapter, from A) is not a difference: a
    report links a figure only when the run made it.
    """
    chapters = {c.get("chapter") for c in b.values()}
    if subset:
        a = {k: v for k, v in a.items() if v.get("chapter") in chapters}
    out = [f"{cid}: only in A" for cid in sorted(set(a) - set(b))]
    out += [f"{cid}: only in B" for cid in sorted(set(b) - set(a))]
    for cid in sorted(set(a) & set(b)):
        ca, cb = a[cid], b[cid]
        for field in sorted(set(ca) | set(cb)):
            va, vb = ca.get(field, "<missing>"), cb.get(field, "<missing>")
            if (subset and field == "figure" and vb is None and isinstance(va, str)
                    and (producers or {}).get(Path(va).stem, chapters_any(chapters))
                    not in chapters):
                continue  # made by a chapter this run did not include
            if _text(va) != _text(vb):
                out.append(f"{cid}.{field}: A = {_text(va)} | B = {_text(vb)}")
    return out


def chapters_any(chapters: set[Any]) -> Any:
    """A chapter of ``chapters`` (an unknown figure is taken as made by the run: compared)."""
    return next(iter(chapters), None)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir_a")
    ap.add_argument("dir_b")
    ap.add_argument("--subset", action="store_true",
                    help="compare only the chapters present in DIR_B")
    args = ap.parse_args(argv)
    try:
        a, b = load_claims(args.dir_a), load_claims(args.dir_b)
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        return 2
    diff = differences(a, b, subset=args.subset, producers=figure_chapters(args.dir_a))
    n = len(set(b) & set(a))
    if diff:
        print(f"{len(diff)} difference(s) ({n} common claims):")
        print("\n".join(diff))
        return 1
    print(f"identical: {n} claims, every field equal")
    return 0


if __name__ == "__main__":
    sys.exit(main())
