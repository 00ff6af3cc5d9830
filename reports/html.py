"""``report.html``: one self-contained page per output folder (jinja2, autoescaped, no network).

:func:`write_report` renders ``templates/report.html.j2`` from a plain dict. The page has
inline CSS and a tiny inline script, and links charts (PNG) and videos (MP4, an HTML5
``<video>``) by paths relative to the output folder, so the folder can be moved, zipped
or opened offline. The script sets ``<body data-media="ok">`` once every image has loaded
and every video has a duration (``"error: SRC, ..."`` otherwise; ``"pending"`` before).

The context (every key optional):

- ``title`` (str), ``subtitle`` (str);
- ``summary``: mapping shown as key / value pairs (e.g. sequence, cameras, lights, frames);
  lists are joined with ", ", floats rounded;
- ``settings``: mapping, shown the same way under "Settings";
- ``stage_times``: mapping stage -> seconds; with ``n_frames`` also per frame;
- ``charts``, ``videos``: lists of ``"rel/path"`` or ``{"src": "rel/path", "caption": str}``;
  a path must be relative and inside the output folder (absolute paths inside ``out_dir``
  are made relative); anything else (a URL, ``..``) is refused with ValueError;
- ``table``: ``{"rows": [dict, ...], "columns": [key, ...] (default: the first row's keys),
  "digits": 3}``: the per-frame table; None, NaN or a missing key is shown as an em dash,
  with a note that an undefined IoU means both masks were empty;
- ``flags``: list of str (warnings);
- ``where``: mapping ``"helps"`` / ``"lags"`` (or any heading) -> list of
  ``{"frame": int | None, "text": str}``: the frames where a method helps or lags;
- ``sections``: list of ``{"id", "heading", "text": [str], "charts": [...], "table": {"rows",
  "columns", "digits"}}``, each shown as its own section after the videos (e.g. "Stability", the
  failure flags), every key but ``id`` and ``heading`` optional.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from pathlib import Path, PurePosixPath
from urllib.parse import quote

from calib.fileio import atomic_path

TEMPLATE = "report.html.j2"
UNDEFINED = "\u2014"  # em dash
TABLE_NOTE = (f"{UNDEFINED} : undefined. An undefined IoU or Dice means both masks were empty "
              "(nothing to compare), which is not a perfect score; means skip it.")
WHERE_HEADINGS = {"helps": "Where it helps", "lags": "Where it lags"}


def _env():
    import jinja2

    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(Path(__file__).with_name("templates"))),
        autoescape=True, undefined=jinja2.StrictUndefined, trim_blocks=False, lstrip_blocks=False,
        keep_trailing_newline=True)


def format_value(v, digits: int = 3) -> str:
    """A value as text: None / NaN -> an em dash, floats to ``digits`` decimals, lists joined."""
    if v is None:
        return UNDEFINED
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, Integral):
        return str(int(v))
    if isinstance(v, Real):
        f = float(v)
        if math.isnan(f):
            return UNDEFINED
        return f"{f:.{digits}f}" if math.isfinite(f) else str(f)
    if isinstance(v, dict):
        return ", ".join(f"{k}={format_value(x, digits)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return ", ".join(format_value(x, digits) for x in v)
    try:  # numpy arrays and scalars without importing numpy
        return format_value(v.tolist(), digits)
    except AttributeError:
        return str(v)


def _cell(v, digits: int) -> dict:
    text = format_value(v, digits)
    if text == UNDEFINED:
        return {"text": text, "cls": "undefined"}
    is_number = isinstance(v, Real) or hasattr(v, "dtype")
    return {"text": text, "cls": "" if is_number else "text"}


def relative_src(src, out_dir) -> str:
    """``src`` as a URL-quoted path relative to ``out_dir``; ValueError if it would leave the folder."""
    out_dir = Path(out_dir)
    s = str(src)
    if "://" in s or s.startswith(("//", "data:", "javascript:", "file:")):
        raise ValueError(f"{s}: the report links only files in its own folder (it opens offline)")
    p = Path(s)
    if p.is_absolute():
        try:
            p = p.resolve().relative_to(out_dir.resolve())
        except ValueError:
            raise ValueError(f"{s}: not inside the report's folder {out_dir}") from None
    rel = PurePosixPath(p.as_posix())
    if ".." in rel.parts or not rel.parts:
        raise ValueError(f"{s}: the report links only files inside its own folder")
    return quote(str(rel))


def _media(items, out_dir) -> list[dict]:
    out = []
    for it in items or []:
        d = {"src": it} if isinstance(it, (str, Path)) else dict(it)
        out.append({"src": relative_src(d["src"], out_dir), "caption": str(d.get("caption") or "")})
    return out


def _pairs(mapping, digits: int = 3) -> list[tuple[str, str]]:
    return [(str(k), format_value(v, digits)) for k, v in (mapping or {}).items()]


def _table(table: dict | None, digits: int = 3) -> dict:
    table = table or {}
    digits = int(table.get("digits", digits))
    rows = list(table.get("rows") or [])
    columns = list(table.get("columns") or (rows[0].keys() if rows else []))
    text_cols = {c for c in columns if rows and all(isinstance(r.get(c), str) for r in rows if r.get(c) is not None)
                 and any(r.get(c) is not None for r in rows)}
    return {"columns": [{"name": str(c), "cls": "text" if c in text_cols else ""} for c in columns],
            "rows": [[_cell(r.get(c), digits) for c in columns] for r in rows], "note": TABLE_NOTE}


def _section(s: dict, out_dir) -> dict:
    return {"id": str(s["id"]), "heading": str(s["heading"]), "text": [str(t) for t in s.get("text") or []],
            "charts": _media(s.get("charts"), out_dir), "table": _table(s.get("table"))}


def report_context(out_dir, context: dict) -> dict:
    """The template's variables from the user-level ``context`` (see the module docstring)."""
    n = context.get("n_frames")
    stage_times = [{"name": str(k), "seconds": format_value(v, 2),
                    "per_frame": format_value(float(v) / n, 3) if n and v is not None else UNDEFINED}
                   for k, v in (context.get("stage_times") or {}).items()]
    where = [(str(k), WHERE_HEADINGS.get(k, str(k)), [{"frame": w.get("frame"), "text": str(w.get("text", ""))}
                                               for w in items])
             for k, items in (context.get("where") or {}).items() if items]
    return {
        "title": str(context.get("title") or "studio report"),
        "subtitle": str(context.get("subtitle") or ""),
        "summary": _pairs(context.get("summary")),
        "settings": _pairs(context.get("settings")),
        "stage_times": stage_times,
        "charts": _media(context.get("charts"), out_dir),
        "videos": _media(context.get("videos"), out_dir),
        "table": _table(context.get("table")),
        "sections": [_section(s, out_dir) for s in context.get("sections") or []],
        "flags": [str(f) for f in context.get("flags") or []],
        "where": where,
    }


def render_report(out_dir, context: dict) -> str:
    """The HTML text of the report for ``context`` (nothing written)."""
    return _env().get_template(TEMPLATE).render(**report_context(out_dir, context))


def write_report(out_dir, context: dict, name: str = "report.html") -> Path:
    """Write ``out_dir/name`` (default report.html) atomically from ``context``; returns its path."""
    out_dir = Path(out_dir)
    html = render_report(out_dir, context).encode("utf-8")  # UTF-8 whatever the locale (the page says so)
    with atomic_path(out_dir / name, force=True) as tmp:
        tmp.write_bytes(html)
    return out_dir / name
