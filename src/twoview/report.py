"""Render a validation record and its figures as one self-contained HTML page (figures inlined as data URIs).

The page reads from the top down: the verdict and what was run (each run's engine, integrator, N, dt, steps,
wall time) with the headline numbers; the figures with their captions; the scene's tables; the checks, the
failed ones first, the others grouped by their comparison kind, each source written once as a numbered
footnote; then what was not evaluated, the notes and the advice.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path

# What each comparison kind asks of a value (twoview.checks.kinds), as the group headings say it.
KIND_MEANING = {
    "relative": "relative: |value − expected| ≤ tolerance · |expected| + allowance",
    "absolute": "absolute: |value − expected| ≤ tolerance + allowance",
    "upper": "upper bounds: value ≤ bound + tolerance + allowance",
    "lower": "lower bounds: value ≥ bound − tolerance − allowance",
    "range": "ranges: lo ≤ value ≤ hi",
}

# How every figure draws what would otherwise hide (twoview.plotting.save, twoview.plotting_review).
FIGURE_CONVENTIONS = ("<p class='src'>In the figures a downward triangle on the bottom of a log axis marks an exact "
                      "0 (drawn at 1e-18; the legend says \u201cexact 0\u201d), and a series equal to another to "
                      "within a pixel is drawn dashed on top of it, its legend entry saying which one it equals.</p>")

STYLE = """
body { font-family: sans-serif; max-width: 1150px; margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.35; }
h2 { margin-top: 1.6em; border-bottom: 1px solid #ccc; } h3 { margin-bottom: 0.3em; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.4em 0 1em; }
td, th { border: 1px solid #bbb; padding: 3px 6px; vertical-align: top; text-align: left; }
th { background: #eee; }
td.num { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
td.name { overflow-wrap: anywhere; max-width: 380px; } td.run { white-space: nowrap; }
table.checks { width: 100%; table-layout: fixed; } table.checks td { overflow-wrap: anywhere; } td.cond { overflow-wrap: anywhere; max-width: 260px; }
tr.bad td { background: #fdd; } td.yes { color: #060; } td.no { color: #b00; font-weight: bold; }
td.name i, .src { font-size: 0.9em; color: #555; }
sup a { text-decoration: none; }
figure { margin: 1.5em 0; } img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #333; margin-top: 0.3em; }
.verdict { font-size: 1.35em; font-weight: bold; padding: 0.4em 0.7em; display: inline-block; }
.verdict.passed { background: #dfd; color: #060; } .verdict.failed { background: #fdd; color: #b00; }
ol.sources li { font-size: 0.85em; color: #444; margin-bottom: 0.3em; }
p.meta { font-size: 0.85em; color: #555; }
"""


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if v is None:
        return "—"
    return html.escape(str(v))


def format_seconds(s) -> str:
    if not isinstance(s, (int, float)):
        return "—"
    if s < 1:
        return f"{s:.2g} s"
    if s < 60:
        return f"{s:.1f} s"
    m, sec = divmod(s, 60)
    return f"{int(m)} min {sec:02.0f} s" if m < 60 else f"{int(m // 60)} h {int(m % 60):02d} min"


def sentence_html(text: str) -> str:
    """Escaped, with a number and its per cent sign kept on one line."""
    return html.escape(text).replace(" %", "&nbsp;%")


def _capital(text: str) -> str:
    return text[:1].upper() + text[1:]


def _scroll(table: str) -> str:
    return f"<div class='scroll'>{table}</div>"


def headline(record: dict) -> dict:
    """The numbers a reader wants first: the largest relative deviation from an expected value and the check
    closest to (or furthest beyond) its limit, from the checks' ``relative_deviation`` and ``band_used``; and
    ``verdict``, the sentence of :func:`verdict_sentence`."""
    out = {"verdict": verdict_sentence(record["checks"])}
    for key, field in (("largest_relative_deviation", "relative_deviation"), ("closest_to_limit", "band_used")):
        items = [(c[field], c["name"]) for c in record["checks"] if isinstance(c.get(field), (int, float))]
        if items:
            value, name = max(items)
            out[key] = {"check": name, field: value}
    return out


# How a group of checks is named, by comparison kind: (one, several); absolute and relative are both equalities.
_GROUPS = (("equality", ("absolute", "relative"), ("equality", "equalities")),
           ("upper", ("upper",), ("upper bound", "upper bounds")),
           ("lower", ("lower",), ("lower bound", "lower bounds")),
           ("range", ("range",), ("range", "ranges")))


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _count(n: int, names: tuple[str, str]) -> str:
    return f"{n} {names[0] if n == 1 else names[1]}"


def _passed_phrase(group: str, checks: list[dict], names) -> str:
    """What the passed checks of one group show, from their values and margins."""
    n = len(checks)
    used = [c["band_used"] for c in checks if isinstance(c.get("band_used"), (int, float))]
    undefined = n - len(used)
    if group == "equality":
        exact = sum(1 for c in checks if c["value"] == c["expected"])
        if exact == n:
            return f"{_count(n, names)} hold exactly" if n > 1 else "1 equality holds exactly"
        text = f"{_count(n, names)} hold to tolerance" if n > 1 else "1 equality holds to tolerance"
        if exact:
            text += f" ({exact} of them exactly)"
    elif group == "range":
        text = f"{n} values lie in their ranges" if n > 1 else "1 value lies in its range"
    else:
        text = f"{_count(n, names)} hold" if n > 1 else f"1 {names[0]} holds"
    if used:
        text += (f" with {_pct(used[0])} of its margin used" if n == 1 else
                 f" with at most {_pct(max(used))} of their margin used")
    if undefined:
        text += f" ({undefined} without a defined margin)" if used else " (no margin defined)"
    return text


def _failed_phrase(group: str, checks: list[dict], names) -> str:
    """What the failed checks of one group show: how far beyond the limit, and how many have no value."""
    n = len(checks)
    missing = sum(1 for c in checks if not isinstance(c.get("value"), (int, float)) or isinstance(c["value"], bool)
                  or not math.isfinite(c["value"]))
    used = [c["band_used"] for c in checks if isinstance(c.get("band_used"), (int, float))]
    verb = {"equality": "miss their expected values" if n > 1 else "misses its expected value",
            "upper": "are exceeded" if n > 1 else "is exceeded",
            "lower": "are not reached" if n > 1 else "is not reached",
            "range": "lie outside their ranges" if n > 1 else "lies outside its range"}[group]
    subject = (f"{n} values" if n > 1 else "1 value") if group == "range" else _count(n, names)
    text = f"{subject} {verb}"
    details = []
    if used:
        details.append(f"{_pct(used[0])} of its margin used" if n == 1 else f"up to {_pct(max(used))} of their margin used")
    if missing:
        details.append("no finite value" if n == 1 else f"{missing} without a finite value")
    return text + (f" ({', '.join(details)})" if details else "")


def verdict_sentence(checks: list[dict]) -> str:
    """The verdict in one sentence, computed from the checks' kinds, values and margins (``band_used``), e.g.
    "all 40 checks pass: 8 equalities hold to tolerance with at most 3 % of their margin used; 32 upper bounds hold
    with at most 45 % of their margin used"; failures first where there are any."""
    n = len(checks)
    if not n:
        return "no check was evaluated: no evidence, not passed"
    failed_parts, passed_parts = [], []
    for group, kinds, names in _GROUPS:
        mine = [c for c in checks if c.get("compare") in kinds]
        bad = [c for c in mine if not c["passed"]]
        good = [c for c in mine if c["passed"]]
        if bad:
            failed_parts.append(_failed_phrase(group, bad, names))
        if good:
            passed_parts.append(_passed_phrase(group, good, names))
    known = {k for _, kinds, _ in _GROUPS for k in kinds}
    other = [c for c in checks if c.get("compare") not in known]
    if any(not c["passed"] for c in other):
        failed_parts.append(f"{sum(not c['passed'] for c in other)} of another kind fail")
    if any(c["passed"] for c in other):
        passed_parts.append(f"{sum(c['passed'] for c in other)} of another kind pass")
    n_bad = sum(not c["passed"] for c in checks)
    if not n_bad:
        return (f"all {n} checks pass: " if n > 1 else "the one check passes: ") + "; ".join(passed_parts)
    text = f"{n_bad} of {n} checks fail: " + "; ".join(failed_parts)
    if passed_parts:
        text += f". {n - n_bad} pass: " + "; ".join(passed_parts)
    return text


def _summary(record: dict) -> str:
    e = html.escape
    n, bad = record["n_checks"], record["n_failed"]
    skipped = record.get("skipped", [])
    variant = "the quick variant (--quick)" if record.get("quick") else "the full validation"
    parts = [f"<p>Scene <b>{e(record['scene'])}</b>, {variant} of <code>validation/{e(record.get('case', ''))}</code>: "
             f"<b>{n - bad} of {n} checks passed</b>" + (f", <b>{bad} failed</b>" if bad else "")
             + (f"; {len(skipped)} not evaluated (listed below)" if skipped else "") + "."]
    runs = record.get("runs", [])
    if runs:
        run_time = sum(r["wall_seconds"] for r in runs if isinstance(r.get("wall_seconds"), (int, float)))
        total = record.get("wall_seconds")
        parts.append(f" {len(runs)} runs, {format_seconds(run_time)} of engine time"
                     + (f", {format_seconds(total)} for the whole validation" if total is not None else "") + ".")
    if record.get("sets"):
        parts.append(" Every run has " + ", ".join(f"<code>{e(x)}</code>" for x in record["sets"])
                     + " over the scene's defaults (which the title describes).")
    parts.append("</p>")
    head = record.get("headline") or headline(record)
    items = [f"<li><b>{sentence_html(_capital(verdict_sentence(record['checks'])))}.</b></li>"]
    if "largest_relative_deviation" in head:
        h = head["largest_relative_deviation"]
        items.append(f"<li>Largest relative deviation from an expected value: "
                     f"<b>{h['relative_deviation']:.3g}</b> ({e(h['check'])}).</li>")
    if "closest_to_limit" in head:
        h = head["closest_to_limit"]
        label = "Furthest beyond its limit" if h["band_used"] > 1 else "Closest to its limit"
        items.append(f"<li>{label}: {e(h['check'])}, margin used <b>{100 * h['band_used']:.3g} %</b> "
                     "(100 % at the limit; defined above the checks).</li>")
    failed = [c["name"] for c in record["checks"] if not c["passed"]]
    if failed:
        items.append("<li>Failed: " + ", ".join(e(f) for f in failed[:8]) + (" …" if len(failed) > 8 else "")
                     + " (first in the checks below).</li>")
    if items:
        parts.append("<ul>" + "".join(items) + "</ul>")
    return "".join(parts)


def _runs_table(runs: list[dict]) -> str:
    if not runs:
        return ""
    e = html.escape
    any_notes = any(r.get("notes") for r in runs)
    shared = _repeated([n for r in runs for n in r.get("notes", [])])
    marks = _Footnotes("run-note", letters=True)
    rows = []
    for r in runs:
        ok = r.get("status") == "ok"
        notes = "; ".join(marks.ref(n) if n in shared else e(n) for n in r.get("notes", []))
        steps = r.get("steps")
        done = r.get("steps_completed")
        steps_text = _fmt(steps) if done in (None, steps) else f"{_fmt(done)} of {_fmt(steps)}"
        ranks = r.get("ranks") or 1
        engine = _fmt(r.get("engine")) + ("" if ranks == 1 else f" ({int(ranks)} ranks)")
        rows.append(f"<tr class='{'' if ok else 'bad'}'><td class='run'>{e(r['name'])}</td><td>{engine}</td>"
                    f"<td>{_fmt(r.get('integrator'))}</td><td class='num'>{_fmt(r.get('n_particles'))}</td>"
                    f"<td class='num'>{_fmt(r.get('dt'))}</td><td class='num'>{steps_text}</td>"
                    f"<td class='num'>{format_seconds(r.get('wall_seconds'))}</td>"
                    f"<td class='{'yes' if ok else 'no'}'>{_fmt(r.get('status'))}</td>"
                    + (f"<td class='src'>{notes}</td>" if any_notes else "") + "</tr>")
    return ("<h3>What was run</h3>" + _scroll(
        "<table><tr><th>run</th><th>engine</th><th>integrator</th><th>N</th><th>dt</th><th>steps</th>"
        "<th>wall time</th><th>status</th>" + ("<th>notes</th>" if any_notes else "") + "</tr>"
        + "".join(rows) + "</table>") + marks.html("Notes shared by several runs"))


def _table(t: dict) -> str:
    e = html.escape
    head = "".join(f"<th>{e(str(c))}</th>" for c in t["columns"])
    body = "".join("<tr>" + "".join(f"<td class='{'num' if isinstance(v, (int, float)) else ''}'>{_fmt(v)}</td>"
                                    for v in row) + "</tr>" for row in t["rows"])
    note = f"<p class='src'>{e(t['note'])}</p>" if t.get("note") else ""
    return f"<h3>{e(t['caption'])}</h3>" + _scroll(f"<table><tr>{head}</tr>{body}</table>") + note


def _figures(figures) -> str:
    e = html.escape
    out = []
    for k, (caption, path) in enumerate(figures, 1):
        data = base64.b64encode(Path(path).read_bytes()).decode()
        out.append(f"<figure><img src='data:image/png;base64,{data}' alt='{e(caption)}'>"
                   f"<figcaption><b>Figure {k}.</b> {e(caption)}</figcaption></figure>")
    return "".join(out)


def _repeated(texts: list[str], longer_than: int = 80) -> set[str]:
    """The texts worth a footnote: longer than a short phrase and met more than once."""
    return {t for t in set(texts) if len(t) > longer_than and texts.count(t) > 1}


class _Footnotes:
    """Numbers each distinct text in order of first use; ``label`` writes the marker (1, 2, ... or a, b, ...)."""

    def __init__(self, prefix: str, letters: bool = False):
        self.prefix, self.letters = prefix, letters
        self.numbers: dict[str, int] = {}

    def label(self, n: int) -> str:
        if not self.letters:
            return str(n)
        out = ""
        while n:
            n, r = divmod(n - 1, 26)
            out = chr(ord("a") + r) + out
        return out

    def ref(self, text: str) -> str:
        n = self.numbers.setdefault(text, len(self.numbers) + 1)
        return f"<sup><a href='#{self.prefix}-{n}'>[{self.label(n)}]</a></sup>"

    def html(self, heading: str) -> str:
        if not self.numbers:
            return ""
        items = "".join(f"<li id='{self.prefix}-{n}' value='{n}'>{html.escape(t)}</li>" for t, n in self.numbers.items())
        kind = " type='a'" if self.letters else ""
        return f"<h3>{heading}</h3><ol class='sources'{kind}>{items}</ol>"


def _check_rows(checks: list[dict], sources: _Footnotes, notes: _Footnotes, repeated: set, show_kind: bool) -> str:
    e = html.escape
    rows = []
    for c in checks:
        expected = ", ".join(_fmt(x) for x in c["expected"]) if isinstance(c["expected"], list) else _fmt(c["expected"])
        used = c.get("band_used")
        note = c.get("note") or ""
        if note in repeated:
            note = f"<br><i>note</i> {notes.ref(note)}"
        elif note:
            note = f"<br><i>{e(note)}</i>"
        kind = f"<td>{e(c.get('compare', ''))}</td>" if show_kind else ""
        rows.append(f"<tr class='{'ok' if c['passed'] else 'bad'}'><td class='name'>{e(c['name'])}{note}</td>{kind}"
                    f"<td class='num'>{_fmt(c['value'])}</td><td class='num'>{expected}</td>"
                    f"<td class='cond'>{e(c.get('condition', ''))}</td>"
                    f"<td class='num'>{'—' if used is None else f'{100 * used:.3g} %'}</td>"
                    f"<td class='{'yes' if c['passed'] else 'no'}'>{'yes' if c['passed'] else 'NO'}</td>"
                    f"<td>{sources.ref(c['source'])}</td></tr>")
    head = ("<tr><th>check</th>" + ("<th>kind</th>" if show_kind else "") + "<th>value</th><th>expected</th>"
            "<th>passes when</th><th>margin used</th><th>passed</th><th>source</th></tr>")
    widths = [31, 7, 11, 11, 21, 8, 5, 6] if show_kind else [36, 11, 11, 22, 8, 6, 6]
    cols = "<colgroup>" + "".join(f"<col style='width: {w}%'>" for w in widths) + "</colgroup>"
    return _scroll(f"<table class='checks'>{cols}{head}{''.join(rows)}</table>")


def _checks(record: dict) -> str:
    """Failed checks first, then the rest grouped by comparison kind, then the numbered sources (and the notes
    that several checks share, lettered)."""
    e = html.escape
    sources, notes = _Footnotes("src"), _Footnotes("note", letters=True)
    repeated = _repeated([c["note"] for c in record["checks"] if c.get("note")])
    failed = [c for c in record["checks"] if not c["passed"]]
    parts = ["<h2>Checks</h2><p class='src'>Margin used: the distance of the value from the expected value as a "
             "fraction of the distance allowed (0 % on the expected value or the middle of a range, 100 % at the "
             "limit, above 100 % outside); for an upper bound value / bound, for a lower bound bound / value. "
             "Sources, and the longer notes that several checks share, are listed after the tables.</p>"]
    if failed:
        parts.append(f"<h3 class='failed'>Failed ({len(failed)})</h3>" + _check_rows(failed, sources, notes, repeated, True))
    kinds = list(KIND_MEANING) + sorted({c.get("compare", "") for c in record["checks"]} - set(KIND_MEANING))
    for kind in kinds:
        group = [c for c in record["checks"] if c["passed"] and c.get("compare", "") == kind]
        if group:
            parts.append(f"<h3>Passed, {e(KIND_MEANING.get(kind, kind))} ({len(group)})</h3>"
                         + _check_rows(group, sources, notes, repeated, False))
    parts.append(sources.html("Sources of the expected values and tolerances"))
    parts.append(notes.html("Notes shared by several checks"))
    return "".join(parts)


def _skipped(record: dict) -> str:
    skipped = record.get("skipped", [])
    if not skipped:
        return ""
    e = html.escape
    return ("<h2>Not evaluated</h2><ul>"
            + "".join(f"<li><b>{e(s['name'])}</b>: {e(s['reason'])}</li>" for s in skipped) + "</ul>")


def render_html(record: dict, figures: list[tuple[str, Path]], notes: list[str], title: str,
                advice: list[str] | None = None, tables: list[dict] | None = None) -> str:
    """The whole page; ``figures``: (caption, PNG path) each, inlined; ``notes`` and ``advice``: lines of text."""
    e = html.escape
    passed = record["passed"]
    verdict = ("PASSED: every check passed" if passed else
               f"FAILED: {record['n_failed']} of {record['n_checks']} checks failed" if record["n_checks"]
               else "FAILED: no check was evaluated")
    skipped_lines = {f"{s['name']}: {s['reason']}" for s in record.get("skipped", [])}
    left_out_listed = any(s["reason"].startswith("left out of --quick") for s in record.get("skipped", []))
    notes = [n for n in notes if n not in skipped_lines and not (left_out_listed and n.startswith("Left out of --quick"))]
    info = ("<h2>Notes</h2><ul>" + "".join(f"<li>{e(n)}</li>" for n in notes) + "</ul>") if notes else ""
    advice_html = ("<h2>Speed and accuracy: advice from these runs</h2><ul>"
                   + "".join(f"<li>{e(a)}</li>" for a in advice) + "</ul>") if advice else ""
    versions = ", ".join(f"{e(k)} {e(str(v))}" for k, v in record.get("versions", {}).items())
    figs = ("<h2>Figures</h2>" + FIGURE_CONVENTIONS + _figures(figures)) if figures else ""
    tabs = ("<h2>Tables</h2>" + "".join(_table(t) for t in tables)) if tables else ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(title)}</title>
<style>{STYLE}</style></head><body>
<h1>{e(title)}</h1>
<p class="verdict {'passed' if passed else 'failed'}">{e(verdict)}</p>
{_summary(record)}
{_runs_table(record.get('runs', []))}
{figs}
{tabs}
{_checks(record)}
{_skipped(record)}
{info}
{advice_html}
<p class="meta">Versions: {versions}.</p>
</body></html>
"""
