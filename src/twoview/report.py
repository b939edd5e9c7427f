"""Render a validation record and its figures as one self-contained HTML page (figures inlined)."""

from __future__ import annotations

import base64
import html
from pathlib import Path


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return html.escape(str(v))


def _table(t: dict) -> str:
    e = html.escape
    head = "".join(f"<th>{e(str(c))}</th>" for c in t["columns"])
    body = "".join("<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in row) + "</tr>" for row in t["rows"])
    note = f"<p class='src'>{e(t['note'])}</p>" if t.get("note") else ""
    return f"<h3>{e(t['caption'])}</h3><table><tr>{head}</tr>{body}</table>{note}"


def render_html(record: dict, figures: list[tuple[str, Path]], notes: list[str], title: str,
                advice: list[str] | None = None, tables: list[dict] | None = None) -> str:
    e = html.escape
    verdict = "PASSED" if record["passed"] else f"FAILED ({record['n_failed']} of {record['n_checks']} checks)"
    rows = []
    for c in record["checks"]:
        cls = "ok" if c["passed"] else "bad"
        expected = ", ".join(_fmt(x) for x in c["expected"]) if isinstance(c["expected"], list) else _fmt(c["expected"])
        rows.append(f"<tr class='{cls}'><td>{e(c['name'])}</td><td>{_fmt(c['value'])}</td>"
                    f"<td>{expected}</td><td>{e(c.get('condition', ''))}</td>"
                    f"<td>{'yes' if c['passed'] else 'NO'}</td><td class='src'>{e(c['source'])}"
                    f"{('<br><i>' + e(c['note']) + '</i>') if c.get('note') else ''}</td></tr>")
    figs = []
    for caption, path in figures:
        data = base64.b64encode(Path(path).read_bytes()).decode()
        figs.append(f"<figure><img src='data:image/png;base64,{data}' alt='{e(caption)}'>"
                    f"<figcaption>{e(caption)}</figcaption></figure>")
    info = "".join(f"<li>{e(n)}</li>" for n in notes)
    advice_html = ("<h2>Speed and accuracy: advice from these runs</h2><ul>"
                   + "".join(f"<li>{e(a)}</li>" for a in advice) + "</ul>") if advice else ""
    versions = ", ".join(f"{e(k)} {e(str(v))}" for k, v in record.get("versions", {}).items())
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(title)}</title>
<style>
body {{ font-family: sans-serif; max-width: 1150px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; font-size: 0.85em; }}
td, th {{ border: 1px solid #bbb; padding: 3px 6px; vertical-align: top; }}
tr.ok td:nth-child(5) {{ color: #060; }} tr.bad {{ background: #fdd; }}
td.src {{ font-size: 0.85em; color: #444; max-width: 480px; }}
figure {{ margin: 1.5em 0; }} img {{ max-width: 100%; }} figcaption {{ font-size: 0.9em; color: #444; }}
.verdict {{ font-size: 1.3em; font-weight: bold; }}
</style></head><body>
<h1>{e(title)}</h1>
<p class="verdict">{e(verdict)}</p>
<p>Scene <b>{e(record['scene'])}</b>. Versions: {versions}.</p>
<h2>Checks</h2>
<table><tr><th>check</th><th>value</th><th>expected</th><th>passes when</th><th>passed</th><th>source</th></tr>
{''.join(rows)}</table>
<h2>Notes</h2><ul>{info}</ul>
{advice_html}
<h2>Figures</h2>
{''.join(figs)}
{''.join(_table(t) for t in tables or ())}
</body></html>
"""
