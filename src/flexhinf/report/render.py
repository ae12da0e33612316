"""Render chapter results to files.  This module only renders; it computes nothing."""

from __future__ import annotations

import base64
import html
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

from ..atomic import write_atomic
from ..experiments.base import ChapterResult, Claim, FigureOut, MediaOut
from .symbols import html_text

#: version of the ``chapters`` record in claims.json (what ``--only`` merges with)
CHAPTERS_FORMAT = 1


def source_line(meta: dict[str, Any]) -> str:
    """"commit <hash>" or, without a git checkout, the installed version."""
    c = meta.get("git_commit")
    if c:
        return f"commit {c}"
    return f"installed version {meta.get('version')}, no git checkout"


def versions_line(meta: dict[str, Any]) -> str:
    """The numeric dependencies' versions, one line."""
    v = meta.get("versions") or {}
    return ", ".join(f"{k} {v[k]}" for k in v)


#: how the report words a claim's ``holds`` (True, False, None)
Verdict = Literal["holds", "does not hold", "not determined"]
_VERDICTS: dict[bool | None, Verdict] = {True: "holds", False: "does not hold",
                                         None: "not determined"}


def _verdict(h: bool | None) -> Verdict:
    return _VERDICTS[h]


def _fmt_measured(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def figure_files(results: Sequence[ChapterResult]) -> dict[str, str]:
    """Figure / animation name -> its file name relative to the output folder."""
    out: dict[str, str] = {}
    for r in results:
        out.update({f.name: f"{f.name}.png" for f in r.figures})
        out.update({m.name: m.file for m in r.media})
    return out


def claim_record(claim: Claim, chapter: str, files: dict[str, str]) -> dict[str, Any]:
    """A claim as written to claims.json: ``figure`` is the relative path of the figure
    that shows the evidence, or ``None`` when no figure of the run has that name."""
    d = claim.to_dict() | {"chapter": chapter}
    d["figure"] = files.get(claim.figure) if claim.figure else None
    return d


def _figure_name(value: Any) -> str | None:
    """The figure name of a claims.json ``figure`` entry (a path, or a bare name as
    written before paths were recorded)."""
    if not value:
        return None
    name = Path(str(value)).name
    for ext in (".png", ".svg", ".gif"):
        if name.endswith(ext):
            return name[: -len(ext)]
    return name


def save_figures(result: ChapterResult, out_dir: Path) -> dict[str, bytes]:
    """Write a chapter's figures as PNG and SVG (atomically), close them, return the PNGs."""
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pngs: dict[str, bytes] = {}
    for f in result.figures:
        if f.figure is None:  # already saved
            continue
        for ext in ("png", "svg"):
            buf = io.BytesIO()
            f.figure.savefig(buf, format=ext, dpi=110)
            write_atomic(out_dir / f"{f.name}.{ext}", buf.getvalue())
            if ext == "png":
                pngs[f.name] = buf.getvalue()
        plt.close(f.figure)
        f.figure = None
    return pngs


def write_outputs(results: Sequence[ChapterResult], out_dir: Path,
                  meta: dict[str, Any], pngs: dict[str, bytes] | None = None
                  ) -> dict[str, Any]:
    """Write figures not yet saved (PNG + SVG), ``claims.json``, ``report.md`` and
    ``report.html``.

    Returns a summary dict with counts (overall and per chapter) and the output folder.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pngs = dict(pngs or {})
    for res in results:
        pngs.update(save_figures(res, out_dir))
        for f in res.figures:
            if f.name not in pngs and (out_dir / f"{f.name}.png").exists():
                pngs[f.name] = (out_dir / f"{f.name}.png").read_bytes()
    files = figure_files(results)
    claims = [claim_record(c, r.chapter, files) for r in results for c in r.claims]
    counts = {
        "claims": len(claims),
        "hold": sum(1 for c in claims if c["holds"] is True),
        "not_hold": sum(1 for c in claims if c["holds"] is False),
        "undetermined": sum(1 for c in claims if c["holds"] is None),
    }
    summary: dict[str, Any] = {
        **counts,
        "by_chapter": {r.chapter: {"claims": len(r.claims),
                                   "hold": sum(1 for c in r.claims if c.holds is True),
                                   "not_hold": sum(1 for c in r.claims if c.holds is False),
                                   "undetermined": sum(1 for c in r.claims if c.holds is None),
                                   "figures": len(r.figures)} for r in results},
    }
    chapters = {r.chapter: {"title": r.title, "notes": r.notes,
                            "figures": [{"name": f.name, "caption": f.caption}
                                        for f in r.figures],
                            "media": [{"name": m.name, "file": m.file, "caption": m.caption}
                                      for m in r.media],
                            "run": (meta.get("chapter_runs") or {}).get(r.chapter, {})}
                for r in results}
    write_atomic(out_dir / "claims.json",
                  json.dumps({"meta": meta | {"summary": summary}, "claims": claims,
                              "chapters": chapters, "chapters_format": CHAPTERS_FORMAT},
                             indent=2))
    write_atomic(out_dir / "report.md", _markdown(results, meta, counts, files))
    write_atomic(out_dir / "report.html", _html(results, meta, counts, pngs, files, out_dir))
    summary["out_dir"] = str(out_dir)
    return summary


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|")


def _markdown(results: Sequence[ChapterResult], meta: dict[str, Any],
              summary: dict[str, int], files: dict[str, str]) -> str:
    lines = ["# flexhinf reproduction report", "",
             f"flexhinf {meta.get('version')} ({source_line(meta)}), "
             f"{meta.get('date')}, mode `{meta.get('mode')}`, {meta.get('duration_s', 0):.0f} s.",
             "", f"Versions: {versions_line(meta)}.", "",
             f"**{summary['hold']} of {summary['claims']} claims hold**, {summary['not_hold']} do "
             f"not, {summary['undetermined']} not determined.", "",
             "| id | thesis | measured | verdict | figure |", "|---|---|---|---|---|"]
    for r in results:
        for c in r.claims:
            m = _fmt_measured(c.measured) + (f" {c.unit}" if c.unit else "")
            fig_file = files.get(c.figure or "")
            lines.append(f"| `{c.id}` | {_md_cell(c.thesis)} | {_md_cell(m)} | "
                         f"{_verdict(c.holds)} | "
                         f"{f'[{c.figure}]({fig_file})' if fig_file else ''} |")
    for r in results:
        lines += ["", f"## {r.title}", ""]
        if r.notes:
            lines += [r.notes, ""]
        for c in r.claims:
            lines.append(f"- **{c.id}** ({_verdict(c.holds)}): {c.how}")
        for f in r.figures:
            lines += ["", f"![{f.name}]({f.name}.png)", "", f"*{f.name}: {f.caption}*"]
        for mo in r.media:
            lines += ["", f"![{mo.name}]({mo.file})", "", f"*{mo.name}: {mo.caption}*"]
    return "\n".join(lines) + "\n"


_CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222}table{border-collapse:collapse;width:100%;font-size:14px}td,th{border:1px solid #ccc;
padding:4px 6px;vertical-align:top}th{background:#f0f0f0}.holds{background:#e6f4e6}
.nothold{background:#fbe4e4}.undet{background:#f4f1de}img{max-width:100%;border:1px solid #ddd}
code{font-size:13px}figure{margin:1.5em 0}figcaption{font-style:italic;font-size:14px}
nav#toc{background:#f7f7f7;border:1px solid #ddd;padding:.5em 1.5em;font-size:14px}
nav#toc ol{margin:.2em 0}a{color:#1a5fb4}li{margin:.15em 0}"""


def _anchor(prefix: str, name: str) -> str:
    """An HTML id: ``prefix-`` + the name with every character outside [A-Za-z0-9._-]
    replaced by ``-``."""
    return prefix + "-" + "".join(ch if ch.isalnum() or ch in "._-" else "-" for ch in name)


def _html(results: Sequence[ChapterResult], meta: dict[str, Any], summary: dict[str, int],
          pngs: dict[str, bytes], files: dict[str, str], out_dir: Path) -> str:
    e = html.escape
    t = html_text
    cls = {True: "holds", False: "nothold", None: "undet"}
    rows = []
    for r in results:
        for c in r.claims:
            m = _fmt_measured(c.measured) + (f" {c.unit}" if c.unit else "")
            fig = (f"<a href='#{_anchor('fig', c.figure)}'>{e(c.figure)}</a>"
                   if c.figure and c.figure in files else "")
            rows.append(f"<tr class='{cls[c.holds]}'><td><a href='#{_anchor('claim', c.id)}'>"
                        f"<code>{e(c.id)}</code></a></td><td>{t(c.thesis)}</td><td>{t(m)}</td>"
                        f"<td>{_verdict(c.holds)}</td><td>{fig}</td></tr>")
    toc = ["<nav id='toc'><h2>Contents</h2><ol>",
           "<li><a href='#claims'>All claims</a></li>"]
    for r in results:
        sub = "".join(f"<li><a href='#{_anchor('fig', name)}'>{e(name)}</a></li>"
                      for name in [*(f.name for f in r.figures), *(m.name for m in r.media)])
        toc.append(f"<li><a href='#{_anchor('ch', r.chapter)}'>{t(r.title)}</a> "
                   f"({len(r.claims)} claims)" + (f"<ol>{sub}</ol>" if sub else "") + "</li>")
    toc.append("</ol></nav>")
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>flexhinf reproduction "
             f"report</title><style>{_CSS}</style></head><body>",
             "<h1>flexhinf reproduction report</h1>",
             f"<p>flexhinf {e(str(meta.get('version')))} ({e(source_line(meta))}), "
             f"{e(str(meta.get('date')))}, mode "
             f"<code>{e(str(meta.get('mode')))}</code>, {meta.get('duration_s', 0):.0f} s.</p>",
             f"<p>Versions: {e(versions_line(meta))}.</p>",
             f"<p><b>{summary['hold']} of {summary['claims']} claims hold</b>, "
             f"{summary['not_hold']} do not, {summary['undetermined']} not determined.</p>",
             *toc, "<h2 id='claims'>All claims</h2>",
             "<table><tr><th>id</th><th>thesis</th><th>measured</th><th>verdict</th>"
             "<th>figure</th></tr>", *rows, "</table>"]
    for r in results:
        parts.append(f"<section id='{_anchor('ch', r.chapter)}'><h2>{t(r.title)}</h2>")
        if r.notes:
            parts.append("".join(f"<p>{t(p)}</p>" for p in r.notes.split("\n\n")))
        items = []
        for c in r.claims:
            link = (f" [<a href='#{_anchor('fig', c.figure)}'>{e(c.figure)}</a>]"
                    if c.figure and c.figure in files else "")
            items.append(f"<li id='{_anchor('claim', c.id)}'><b>{e(c.id)}</b> "
                         f"({_verdict(c.holds)}){link}: {t(c.how)}</li>")
        parts.append("<ul>" + "".join(items) + "</ul>")
        for f in r.figures:
            if f.name not in pngs:  # a merged chapter whose PNG was removed
                parts.append(f"<p>(figure {e(f.name)} missing from the folder)</p>")
                continue
            data = base64.b64encode(pngs[f.name]).decode("ascii")
            parts.append(f"<figure id='{_anchor('fig', f.name)}'><img alt='{e(f.name)}' "
                         f"src='data:image/png;base64,{data}'><figcaption>{e(f.name)} "
                         f"(<a href='{e(f.name)}.png'>PNG</a>, <a href='{e(f.name)}.svg'>SVG</a>)"
                         f": {t(f.caption)}</figcaption></figure>")
        for mo in r.media:
            path = Path(out_dir) / mo.file
            if not path.exists():
                parts.append(f"<p>(animation {e(mo.name)} missing from the folder)</p>")
                continue
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            parts.append(f"<figure id='{_anchor('fig', mo.name)}'><img alt='{e(mo.name)}' "
                         f"src='data:image/gif;base64,{data}'><figcaption>{e(mo.name)} "
                         f"(<a href='{e(mo.file)}'>GIF</a>): {t(mo.caption)}</figcaption>"
                         f"</figure>")
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def load_results(out_dir: Path) -> tuple[list[ChapterResult], dict[str, Any]] | None:
    """The chapters recorded in ``out_dir/claims.json`` (for ``reproduce --only`` merges).

    Returns ``None`` when there is no claims.json; raises ``ValueError`` when there is one
    that cannot be merged with (unreadable, or written before chapters were recorded).
    Figures are referenced by name (their PNG files stay in ``out_dir``).
    """
    path = Path(out_dir) / "claims.json"
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path} is not readable JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("chapters_format") != CHAPTERS_FORMAT:
        raise ValueError(f"{path} has no chapter records (written by an older flexhinf)")
    out = []
    claims_by_ch = _claims_by_chapter(data)
    for key, rec in data["chapters"].items():
        out.append(ChapterResult(
            chapter=key, title=str(rec.get("title", key)),
            claims=[_claim(c, path) for c in claims_by_ch.get(key, [])],
            figures=[FigureOut(name=f["name"], figure=None, caption=f.get("caption", ""))
                     for f in rec.get("figures", [])], notes=str(rec.get("notes", "")),
            media=[MediaOut(name=str(mo.get("name") or Path(mo["file"]).stem),
                            file=mo["file"], caption=str(mo.get("caption", "")))
                   for mo in rec.get("media", [])
                   if isinstance(mo, dict) and _safe_file(mo.get("file"))]))
    return out, data.get("meta", {})


def _claim(rec: dict[str, Any], path: Path) -> Claim:
    """A claim of claims.json back as a :class:`Claim` (its text fields must be strings)."""
    text = {}
    for k in ("id", "thesis", "unit", "how"):
        v = rec.get(k)
        if not isinstance(v, str):
            raise ValueError(f"{path}: claim {rec.get('id')!r} has no text field {k!r} (got "
                             f"{v!r}); it was not written by flexhinf")
        text[k] = v
    return Claim(id=text["id"], thesis=text["thesis"], measured=rec.get("measured"),
                 unit=text["unit"], holds=rec.get("holds"), how=text["how"],
                 figure=_figure_name(rec.get("figure")))


def _safe_file(name: Any) -> bool:
    """A media file name recorded in claims.json is a plain file name in the folder."""
    return isinstance(name, str) and bool(name) and Path(name).name == name \
        and not name.startswith(".")


def _claims_by_chapter(data: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """Claims grouped by the chapter that produced them (recorded in ``chapter``)."""
    out: dict[str, list[dict[str, Any]]] = {}
    for c in data.get("claims", []):
        out.setdefault(str(c.get("chapter", "")), []).append(c)
    return out
