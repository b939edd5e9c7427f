"""``twoview validate all`` end to end on small real validations: sph-gas (with one deliberately wrong
expectation, so that a failure reaches junit.xml and index.html), heat-conduction --quick (passes), and md-column
made to raise while its case loads (a scene error, which must not stop the others)."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from test_report import assert_page_sound
from twoview.cli import main
from twoview.workflows import validate as v
from twoview.workflows.validate_all import SuiteProgress, suite_scenes

SCENES = "sph-gas,heat-conduction,md-column"


def _wrong_sph_gas_order(real):
    """load_case with sph-gas's energy order expected at 3 (Verlet's is 2: the true value fails) and md-column's
    case raising."""

    def load(path):
        if Path(path).stem == "md-column":
            raise RuntimeError("a deliberate failure while loading the md-column case")
        case = real(path)
        if case.scene != "sph-gas":
            return case
        checks = tuple(dataclasses.replace(c, expected=3.0) if c.name == "energy_order" else c for c in case.checks)
        return dataclasses.replace(case, checks=checks)

    return load


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite") / "va"
    err = io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(v, "load_case", _wrong_sph_gas_order(v.load_case))
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()) as stdout:
            code = main(["validate", "all", "--quick", "--scenes", SCENES, "-o", str(out)])
    return {"out": out, "code": code, "stderr": err.getvalue(), "stdout": stdout.getvalue()}


def test_exit_code_one_and_a_folder_per_scene(suite):
    out = suite["out"]
    assert suite["code"] == 1  # a failed check and a scene error
    assert sorted(p.name for p in out.iterdir()) == ["heat-conduction", "index.html", "junit.xml", "md-column",
                                                     "sph-gas", "suite.json"]
    for scene in ("sph-gas", "heat-conduction"):
        assert {p.name for p in (out / scene).iterdir()} == {"report.html", "report.json", "runs", "figures"}
    assert "deliberate failure" in (out / "md-column" / "error.txt").read_text()
    assert "FAILED sph-gas energy_order" in suite["stdout"]
    assert "ERROR md-column: RuntimeError: a deliberate failure" in suite["stdout"]


def test_junit_counts_match_each_report(suite):
    out = suite["out"]
    root = ET.parse(out / "junit.xml").getroot()
    suites = {ts.get("name"): ts for ts in root.findall("testsuite")}
    assert list(suites) == SCENES.split(",")  # in the order asked
    totals = dict.fromkeys(("tests", "failures", "errors", "skipped"), 0)
    for scene in ("sph-gas", "heat-conduction"):
        rec = json.loads((out / scene / "report.json").read_text())
        ts = suites[scene]
        n_skip = len(rec["skipped"])
        want = {"tests": rec["n_checks"] + n_skip, "failures": rec["n_failed"], "errors": 0, "skipped": n_skip}
        assert {k: int(ts.get(k)) for k in want} == want
        cases = ts.findall("testcase")
        assert [c.get("name") for c in cases] == [c["name"] for c in rec["checks"]] + [s["name"] for s in rec["skipped"]]
        assert sum(c.find("failure") is not None for c in cases) == rec["n_failed"]
        assert sum(c.find("skipped") is not None for c in cases) == n_skip
        assert float(ts.get("time")) >= sum(r["wall_seconds"] for r in rec["runs"])  # the scene's runs are in it
        for k in totals:
            totals[k] += want[k]
    sph = json.loads((out / "sph-gas" / "report.json").read_text())
    # the wrong expectation is the only failure: energy_order (measured ~2, Verlet's order) against 3 +- 0.3
    assert [c["name"] for c in sph["checks"] if not c["passed"]] == ["energy_order[lammps fix sph, dt and dt/2]"]
    fail = suites["sph-gas"].find("testcase/failure")
    c = next(c for c in sph["checks"] if not c["passed"])
    assert fail.get("message") == (f"value {c['value']:.6g}, expected 3 (|value - 3| <= 0.3), tolerance 0.3; "
                                   f"source {c['source']}")
    heat = json.loads((out / "heat-conduction" / "report.json").read_text())
    assert heat["passed"] and heat["quick"]
    err = suites["md-column"]
    assert (err.get("tests"), err.get("errors"), err.get("failures")) == ("1", "1", "0")
    assert "deliberate failure" in err.find("testcase/error").get("message")
    totals["tests"] += 1
    totals["errors"] += 1
    assert {k: int(root.get(k)) for k in totals} == totals


def test_junit_testcase_times_add_up_to_each_scene_and_the_suite(suite):
    # a CI that sums the testcases must see each scene's real time: the testcases of a scene sum to its testsuite
    # time (to the 1 ms each time is written to), which holds its runs; the scenes sum to at most the suite's total
    root = ET.parse(suite["out"] / "junit.xml").getroot()
    scene_times = []
    for ts in root.findall("testsuite"):
        cases = ts.findall("testcase")
        total = float(ts.get("time"))
        assert sum(float(c.get("time")) for c in cases) == pytest.approx(total, abs=1e-3 * len(cases)), ts.get("name")
        scene_times.append(total)
        if ts.get("name") != "md-column":  # the error's lone testcase carries the whole scene
            rec = json.loads((suite["out"] / ts.get("name") / "report.json").read_text())
            runs = sum(r["wall_seconds"] for r in rec["runs"])
            assert sum(float(c.get("time")) for c in cases if c.find("skipped") is None) >= runs - 1e-3 * len(cases)
    assert sum(scene_times) <= float(root.get("time")) + 1e-3


def test_index_and_every_report_are_sound(suite):
    out = suite["out"]
    index = (out / "index.html").read_text()
    page = assert_page_sound(index, out)  # parses; its relative links name existing files
    assert {"sph-gas/report.html", "heat-conduction/report.html", "md-column/error.txt"} <= set(page.links)
    text = "".join(page.text)
    assert text.index("sph-gas") < text.index("FAILED", text.index("sph-gas"))
    saved = json.loads((out / "suite.json").read_text())
    assert [s["verdict"] for s in saved["scenes"]] == ["FAILED", "passed", "error"] and not saved["passed"]
    for scene in ("sph-gas", "heat-conduction"):
        rec = json.loads((out / scene / "report.json").read_text())
        html_text = (out / scene / "report.html").read_text()
        p = assert_page_sound(html_text, out / scene)
        assert len(p.images) == len(rec["figures"]) >= 1  # every figure inlined, as a PNG
        body = "".join(p.text)
        checks = body[body.index("Checks"):]
        failed = [c["name"] for c in rec["checks"] if not c["passed"]]
        passed = [c["name"] for c in rec["checks"] if c["passed"]]
        if failed:
            assert max(checks.index(n) for n in failed) < min(checks.index(n) for n in passed)
        for r in rec["runs"]:  # each run is named in the summary table
            assert r["name"] in body and (out / scene / r["dir"] / "summary.json").is_file()


def test_progress_one_line_per_run_and_the_suite_lines(suite):
    lines = suite["stderr"].splitlines()
    runs = sum(len(json.loads((suite["out"] / s / "report.json").read_text())["runs"])
               for s in ("sph-gas", "heat-conduction"))
    # not a terminal: each run prints its final progress line once (the engines report the last step twice)
    assert sum(" step " in line and "(100%)" in line for line in lines) == runs
    assert [line.split(":")[0] for line in lines if line.startswith("validate all [")] == \
        ["validate all [----------] scene 1 of 3", "validate all [###-------] scene 2 of 3",
         "validate all [#######---] scene 3 of 3"]


def test_time_left_is_the_mean_of_the_scenes_done():
    bar = SuiteProgress(5, enabled=False)
    assert bar.estimate_left() is None
    bar.finish("a", "passed", "", 10.0)
    bar.finish("b", "passed", "", 20.0)
    assert bar.estimate_left() == pytest.approx(45.0)  # mean 15 s times 3 scenes left


def test_bad_scene_names_exit_2_and_write_nothing(tmp_path, capsys):
    assert main(["validate", "all", "--scenes", "chain,no-such-scene", "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "'no-such-scene'" in err and ", ".join(suite_scenes()) in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()
    assert main(["validate", "chain", "--scenes", "chain", "-o", str(tmp_path / "y")]) == 2
    assert not (tmp_path / "y").exists()


def test_quiet_prints_no_progress(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(v, "load_case", _wrong_sph_gas_order(v.load_case))
    assert main(["-q", "validate", "all", "--scenes", "md-column", "-o", str(tmp_path / "q")]) == 1
    cap = capsys.readouterr()
    assert cap.err == "" and "0 of 1 scenes passed" in cap.out


def test_a_stopped_suite_leaves_nothing(tmp_path):
    # SIGTERM (what a batch scheduler sends) once the first scene is complete in the staging folder: exit 143,
    # and neither the output folder nor its staging remains.
    out = tmp_path / "va"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen([sys.executable, "-m", "twoview", "-q", "validate", "all", "--scenes",
                          "sph-gas,heat-conduction", "-o", str(out)], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".va.partial-*/sph-gas/report.json")):
        assert p.poll() is None and time.monotonic() < deadline, p.communicate()
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143, err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_checks_that_do_not_apply_are_reported_as_skipped(tmp_path):
    # With every mode excited the single-mode Verlet bound (w dt)^2/4 does not apply (twoview.physics.theory):
    # its 12 checks (6 timesteps x 2 engines) become "not applicable" items; the other 25 of the chain's 37 run.
    from twoview.suite_report import junit_xml
    from twoview.workflows.validate_all import suite_record

    rec = v.validate("chain", tmp_path / "c", sets=["mode=all"], progress=False)
    assert rec["passed"] and rec["n_checks"] == 25 and len(rec["skipped"]) == 12
    assert all(s["name"].startswith("verlet_max_abs_rel_error[") and s["reason"].startswith(
        "not applicable (the (w dt)^2/4 bound holds for a chain started in a single mode") for s in rec["skipped"])
    html_text = (tmp_path / "c" / "report.html").read_text()
    body = "".join(assert_page_sound(html_text, tmp_path / "c").text)
    assert body.index("Not evaluated") < body.index(rec["skipped"][0]["name"])
    entry = {"scene": "chain", "verdict": "passed", "wall_seconds": rec["wall_seconds"], "report": "c/report.html",
             "record": rec}
    ts = ET.fromstring(junit_xml(suite_record([entry], False, rec["wall_seconds"], ""))).find("testsuite")
    assert (ts.get("tests"), ts.get("skipped"), ts.get("failures")) == ("37", "12", "0")
    assert rec["sets"] == ["mode=all"]
