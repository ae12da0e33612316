"""Data types shared by the experiments (one module per thesis chapter) and the report.

An experiment is a function ``run(ctx: RunContext) -> ChapterResult``.  It computes
everything at call time (nothing is copied from the thesis into ``measured``), and each
claim's ``holds`` follows from the measurement and the criterion stated in ``how``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from .._version import __version__
from ..atomic import write_atomic

Mode = Literal["fast", "default", "full"]


@functools.lru_cache(maxsize=64)
def code_version(module: str) -> str:
    """``"<package version>+<sha256 of the module's source, 16 hex>"`` of an imported module.

    Used in cache and sweep-run keys instead of hand-bumped version numbers: editing the
    experiment module (or installing another flexhinf version) changes the key, so stale
    results are recomputed.  Changes in lower layers are caught by the package version only.
    """
    mod = sys.modules.get(module)
    path = getattr(mod, "__file__", None)
    try:
        src = Path(path).read_bytes() if path else b""
    except OSError:
        src = b""
    return f"{__version__}+{hashlib.sha256(src).hexdigest()[:16]}"


def value_checksum(value: Any) -> str:
    """SHA-256 of the canonical JSON of a cached value (sorted keys, floats as written)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), default=float)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class Claim:
    """One claim of the thesis, checked.

    Attributes
    ----------
    id : str
        Stable identifier, e.g. ``"ch5.max_step.linear"``.
    thesis : str
        The statement or value as printed, with its location.
    measured : float | bool | str | None
        What we measured (``None`` if it could not be measured).
    unit : str
        Unit of ``measured`` ("" if none).
    holds : bool | None
        Verdict by the stated criterion; ``None`` when not decidable.
    how : str
        Method, resolution and settings, and the criterion for ``holds``.
    figure : str | None
        Name of the figure (or animation) that shows the evidence, without extension.  In
        ``claims.json`` it is written as the file's path relative to the folder
        (``"fig5_maxstep.png"``), or ``null`` when the chapter drew no such figure.
    """

    id: str
    thesis: str
    measured: float | bool | str | None
    unit: str
    holds: bool | None
    how: str
    figure: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"id": self.id, "thesis": self.thesis, "measured": self.measured,
                "unit": self.unit, "holds": self.holds, "how": self.how,
                "figure": self.figure}


@dataclass
class FigureOut:
    """A figure to be written as ``<name>.png`` and ``<name>.svg`` (a matplotlib Figure)."""

    name: str
    figure: Any
    caption: str


@dataclass
class MediaOut:
    """A file the experiment wrote itself into the output folder (e.g. a GIF animation).

    ``file`` is the name relative to the output folder (``"<name>.gif"``).
    """

    name: str
    file: str
    caption: str


@dataclass
class ChapterResult:
    """What one chapter's experiment produced."""

    chapter: str
    title: str
    claims: list[Claim] = field(default_factory=list)
    figures: list[FigureOut] = field(default_factory=list)
    notes: str = ""  # markdown: readings chosen, discrepancies found
    media: list[MediaOut] = field(default_factory=list)


@dataclass
class RunContext:
    """Settings of a reproduction run passed to every experiment.

    ``cache`` stores finished pieces (JSON-serialisable values keyed by a hash of their
    inputs) under ``out_dir/.cache`` so an interrupted run resumes; see :meth:`cached`.
    """

    mode: Mode = "default"
    out_dir: Path = Path("flexhinf-results")
    jobs: int = 2
    scheduler: str | None = None
    progress: Callable[[str], None] = lambda msg: None
    show_progress: bool = False  # progress bars for sweeps (on a terminal)

    def resolution(self, fast: Any, default: Any, full: Any) -> Any:
        """Pick a setting by run mode."""
        return {"fast": fast, "default": default, "full": full}[self.mode]

    # ----------------------------------------------------------------- caching
    def _cache_path(self, key: dict[str, Any]) -> Path:
        h = hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()
        return self.out_dir / ".cache" / f"{h[:32]}.json"

    def cached(self, key: dict[str, Any], compute: Callable[[], Any], *,
               code: str | None = None) -> Any:
        """Return the cached value for ``key`` or compute, store (atomically) and return it.

        The stored key is ``key`` plus the code version ``code`` (default:
        :func:`code_version` of the module that defines ``compute``, i.e. the package
        version and a hash of the experiment's source).  Each entry records the key, the
        package version and the SHA-256 of its value; an entry whose key, version or checksum
        does not match (another version, edited code, a hand-edited or truncated file) is
        ignored and recomputed.  The checksum detects accidents, it is not a signature: the
        cache folder must be as trusted as the output folder.
        """
        code = code if code is not None else code_version(
            getattr(compute, "__module__", None) or __name__)
        full = {"key": key, "code": code}
        path = self._cache_path(full)
        if path.exists():
            try:
                entry = json.loads(path.read_text())
                if (isinstance(entry, dict) and entry.get("version") == __version__
                        and entry.get("code") == code
                        and json.dumps(entry.get("key"), sort_keys=True, default=float)
                        == json.dumps(key, sort_keys=True, default=float)
                        and entry.get("sha256") == value_checksum(entry.get("value"))):
                    return entry["value"]
            except (OSError, ValueError, KeyError, TypeError):
                pass
        value = compute()
        path.parent.mkdir(parents=True, exist_ok=True)
        entry = {"key": key, "code": code, "version": __version__,
                 "sha256": value_checksum(value), "value": value}
        write_atomic(path, json.dumps(entry, default=float))
        return value
