"""The outputs of ``twoview validate all``: index.html (one line per scene) and junit.xml (for CI systems).

Both are pure functions of the suite record that twoview.workflows.validate_all assembles::

    {"passed", "quick", "wall_seconds", "n_scenes", "n_checks", "n_failed", "n_skipped", "n_errors", "versions",
     "scenes": [{"scene", "verdict" ("passed" | "FAILED" | "error"), "wall_seconds", "report" (path of its
                 report.html, relative to the suite folder, or None), "error" (one line, for "error"),
                 "error_file", "record" (its report.json content, None for "error")}]}

junit.xml follows the JUnit XML layout that GitLab, Jenkins and GitHub Actions' JUnit reporters read:
``<testsuites>``, one ``<testsuite name=SCENE>`` per scene, one ``<testcase classname=SCENE name=CHECK>`` per
check, its ``time`` its share of the scene's wall time (:func:`scene_time_shares`: the testcases of a scene
sum to its ``<testsuite time>``); a failed check carries ``<failure>``, a check that was not evaluated
``<skipped>``, and a scene whose validation raised an error one ``<testcase>`` with ``<error>``.
"""

from __future__ import annotations

import html
import math
import re
import xml.etree.ElementTree as ET

from .report import STYLE, format_seconds, sentence_html, verdict_sentence

_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f]")


def _text(s) -> str:
    """Text XML 1.0 can carry (control characters removed)."""
    return _NOT_XML.sub("", str(s))


def _num(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_num(x) for x in v) + "]"
    return str(v)


def failure_message(c: dict) -> str:
    """One line: ``value V, expected E (condition), tolerance T; source S``."""
    return (f"value {_num(c['value'])}, expected {_num(c['expected'])} ({c.get('condition', '')}), "
            f"tolerance {_num(c['tolerance'])}; source {c['source']}")


def _check_details(c: dict) -> str:
    lines = [f"value:      {c['value']!r}", f"expected:   {c['expected']!r}", f"compare:    {c.get('compare', '')}",
             f"tolerance:  {c['tolerance']!r}", f"allowance:  {c.get('allowance', 0)!r}",
             f"passes when {c.get('condition', '')}", f"source:     {c['source']}"]
    if c.get("note"):
        lines.append(f"note:       {c['note']}")
    return "\n".join(lines)


def scene_counts(entry: dict) -> dict:
    """tests, failures, errors, skipped of one scene as junit.xml counts them."""
    rec = entry.get("record")
    if entry["verdict"] == "error" or rec is None:
        return {"tests": 1, "failures": 0, "errors": 1, "skipped": 0}
    skipped = len(rec.get("skipped", []))
    failures = rec["n_failed"] + (1 if rec["n_checks"] == 0 else 0)
    return {"tests": rec["n_checks"] + skipped + (1 if rec["n_checks"] == 0 else 0), "failures": failures,
            "errors": 0, "skipped": skipped}


def _number(v) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else 0.0


def scene_time_shares(entry: dict) -> tuple[list[float], list[float], float]:
    """The scene's wall time shared among its testcases, so that a CI summing them sees the scene's real time:
    (one per check, one per check not evaluated, the lone ``validation`` testcase of an error or of a case with no
    check).  A check gets its evaluation time, an equal share of each run it measures (a run measured by three
    checks gives each a third) and an equal share of the rest (runs no check measures, the figures, the report);
    a check not evaluated gets nothing."""
    total = _number(entry.get("wall_seconds"))
    rec = entry.get("record")
    if entry.get("verdict") == "error" or rec is None:
        return [], [], total
    checks, n_skipped = rec["checks"], len(rec.get("skipped", []))
    if not checks:
        return [], [0.0] * n_skipped, total
    share = [_number(c.get("seconds")) for c in checks]
    for run in rec.get("runs", []):
        users = [k for k, c in enumerate(checks) if run.get("name") in c.get("runs", ())]
        for k in users:
            share[k] += _number(run.get("wall_seconds")) / len(users)
    assigned = sum(share)
    if assigned > total:  # the parts were timed apart from the whole: scale them to it
        share = [s * total / assigned for s in share]
    else:
        share = [s + (total - assigned) / len(checks) for s in share]
    return share, [0.0] * n_skipped, 0.0


def junit_xml(suite: dict) -> str:
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    root = ET.Element("testsuites", name="twoview validate" + (" --quick" if suite.get("quick") else ""))
    for entry in suite["scenes"]:
        scene, counts = entry["scene"], scene_counts(entry)
        for k in totals:
            totals[k] += counts[k]
        ts = ET.SubElement(root, "testsuite", name=scene, time=f"{entry['wall_seconds']:.3f}",
                           **{k: str(v) for k, v in counts.items()})
        if suite.get("timestamp"):
            ts.set("timestamp", suite["timestamp"])
        rec = entry.get("record")
        check_times, skipped_times, lone_time = scene_time_shares(entry)
        if entry["verdict"] == "error" or rec is None:
            tc = ET.SubElement(ts, "testcase", classname=scene, name="validation", time=f"{lone_time:.3f}")
            err = ET.SubElement(tc, "error", message=_text(entry.get("error", "the validation raised an error")),
                                type=_text(entry.get("error_type", "error")))
            err.text = _text(entry.get("traceback", ""))
            continue
        for c, seconds in zip(rec["checks"], check_times):
            tc = ET.SubElement(ts, "testcase", classname=scene, name=_text(c["name"]), time=f"{seconds:.3f}")
            if not c["passed"]:
                f = ET.SubElement(tc, "failure", message=_text(failure_message(c)), type=_text(c.get("compare", "")))
                f.text = _text(_check_details(c))
        for s, seconds in zip(rec.get("skipped", []), skipped_times):
            tc = ET.SubElement(ts, "testcase", classname=scene, name=_text(s["name"]), time=f"{seconds:.3f}")
            ET.SubElement(tc, "skipped", message=_text(s["reason"]))
        if rec["n_checks"] == 0:
            tc = ET.SubElement(ts, "testcase", classname=scene, name="validation", time=f"{lone_time:.3f}")
            ET.SubElement(tc, "failure", message="no check was evaluated: no evidence, not passed", type="empty")
    for k, v in totals.items():
        root.set(k, str(v))
    root.set("time", f"{suite['wall_seconds']:.3f}")
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _row(entry: dict) -> str:
    e = html.escape
    verdict, rec = entry["verdict"], entry.get("record")
    cls = {"passed": "yes", "FAILED": "no", "error": "no"}.get(verdict, "")
    if rec is not None:
        n, bad = rec["n_checks"], rec["n_failed"]
        checks = f"{n - bad} of {n}"
        skipped = str(len(rec.get("skipped", []))) if rec.get("skipped") else ""
        failed = [c["name"] for c in rec["checks"] if not c["passed"]]
        detail = (", ".join(e(f) for f in failed[:4]) + (f" and {len(failed) - 4} more" if len(failed) > 4 else "")
                  if failed else sentence_html(verdict_sentence(rec["checks"])))
    else:
        checks, skipped, detail = "—", "", e(entry.get("error", ""))
    link = entry.get("report") or entry.get("error_file")
    link_html = f"<a href='{e(link)}'>{'report' if entry.get('report') else 'error log'}</a>" if link else ""
    return (f"<tr class='{'bad' if verdict != 'passed' else ''}'><td><b>{e(entry['scene'])}</b></td>"
            f"<td class='{cls}'>{e(verdict)}</td><td class='num'>{checks}</td><td class='num'>{skipped}</td>"
            f"<td class='num'>{format_seconds(entry['wall_seconds'])}</td><td>{link_html}</td>"
            f"<td class='name'>{detail}</td></tr>")


def render_index(suite: dict) -> str:
    e = html.escape
    n_scenes, n_checks, n_failed = suite["n_scenes"], suite["n_checks"], suite["n_failed"]
    bad_scenes = sum(s["verdict"] != "passed" for s in suite["scenes"])
    verdict = ("PASSED: every check of every scene passed" if suite["passed"] else
               f"FAILED: {bad_scenes} of {n_scenes} scenes did not pass")
    variant = "the quick variants (--quick)" if suite.get("quick") else "the full validations"
    errors = f"; {suite['n_errors']} scene{'s' if suite['n_errors'] != 1 else ''} raised an error" \
        if suite["n_errors"] else ""
    versions = ", ".join(f"{e(k)} {e(str(v))}" for k, v in suite.get("versions", {}).items())
    rows = "".join(_row(s) for s in suite["scenes"])
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>twoview validation suite</title>
<style>{STYLE}</style></head><body>
<h1>twoview validation suite</h1>
<p class="verdict {'passed' if suite['passed'] else 'failed'}">{e(verdict)}</p>
<p>{n_scenes} scenes, {variant}: <b>{n_checks} checks, {n_checks - n_failed} passed, {n_failed} failed</b>,
{suite['n_skipped']} not evaluated{errors}. Total wall time <b>{format_seconds(suite['wall_seconds'])}</b>.
Machine-readable: <a href="junit.xml">junit.xml</a> (JUnit XML), <a href="suite.json">suite.json</a>.</p>
<div class="scroll"><table class="checks">
<colgroup><col style="width: 16%"><col style="width: 9%"><col style="width: 11%"><col style="width: 10%">
<col style="width: 10%"><col style="width: 8%"><col style="width: 36%"></colgroup>
<tr><th>scene</th><th>verdict</th><th>checks passed</th><th>not evaluated</th><th>wall time</th><th>report</th>
<th>failed checks / error, or what the checks show</th></tr>
{rows}
</table></div>
<p class="meta">Started {e(suite.get('timestamp', ''))} UTC. Versions: {versions}.</p>
</body></html>
"""
