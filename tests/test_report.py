"""The validation page, index.html and junit.xml from hand-made records (no run is made here)."""

from __future__ import annotations

import base64
import re
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import pytest

from twoview.checks.kinds import Check, band_used, relative_deviation, report_record
from twoview.report import headline, render_html, verdict_sentence
from twoview.suite_report import failure_message, junit_xml, render_index, scene_time_shares

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


class PageReader(HTMLParser):
    """Parses a page, checking that every element is closed in order, and collects images, links and text."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.problems, self.images, self.links, self.text = [], [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag == "a" and "href" in a:
            self.links.append(a["href"])
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.problems.append(f"</{tag}> closes {self.stack[-1] if self.stack else 'nothing'}")
        else:
            self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def read_page(text: str) -> PageReader:
    """The parsed page; fails on an unclosed or misnested element."""
    p = PageReader()
    p.feed(text)
    p.close()
    assert not p.problems and not p.stack, (p.problems, p.stack)
    return p


def png_bytes(src: str) -> bytes:
    assert src.startswith("data:image/png;base64,"), src[:40]
    return base64.b64decode(src.split(",", 1)[1], validate=True)


def assert_page_sound(html_text: str, folder: Path | None = None) -> PageReader:
    """Parses; every inlined image decodes to PNG bytes; every relative link of the page names an existing file."""
    page = read_page(html_text)
    for src in page.images:
        assert png_bytes(src).startswith(PNG_SIGNATURE)
    for href in page.links:
        if href.startswith("#"):
            assert f"id='{href[1:]}'" in html_text, href
        elif folder is not None and not re.match(r"^[a-z]+:", href):
            assert (folder / href).is_file(), href
    return page


# --- margins and deviations, by exact arithmetic -----------------------------------------------------------------

def test_band_used_is_the_distance_as_a_fraction_of_the_allowed_distance():
    # absolute: |1.05 - 1| / (0.1) = 0.5; tolerance and allowance add: |1.3 - 1| / (0.1 + 0.2) = 1 (on the limit)
    assert band_used("absolute", 1.05, 1.0, 0.1, 0.0) == pytest.approx(0.5, rel=1e-12)
    assert band_used("absolute", 1.3, 1.0, 0.1, 0.2) == pytest.approx(1.0, rel=1e-12)
    # relative: the band is 0.1 * |-2| = 0.2 wide each side; -2.3 lies 0.3 from -2: 1.5 (outside: failed)
    assert band_used("relative", -2.3, -2.0, 0.1, 0.0) == pytest.approx(1.5, rel=1e-12)
    # a range [0, 4]: the middle is 2, the half-width 2; 3 uses half of it
    assert band_used("range", 3.0, [0.0, 4.0], 0.0, 0.0) == pytest.approx(0.5, rel=1e-12)
    # bounds: value / bound for an upper bound (1e-12 + 1e-12 allowance), bound / value for a lower bound
    assert band_used("upper", 5e-13, 1e-12, 0.0, 1e-12) == pytest.approx(0.25, rel=1e-12)
    assert band_used("lower", 4.0, 2.5, 0.5, 0.0) == pytest.approx(0.5, rel=1e-12)
    # undefined: a missing value, an upper bound at 0, a lower bound at or below 0
    assert band_used("absolute", None, 1.0, 0.1, 0.0) is None
    assert band_used("upper", 1.0, 0.0, 0.0, 0.0) is None
    assert band_used("lower", 1.0, 0.0, 0.0, 0.0) is None


def test_relative_deviation_only_against_an_expected_value():
    assert relative_deviation("relative", 1.02, 1.0) == pytest.approx(0.02, rel=1e-12)
    assert relative_deviation("absolute", -3.0, -4.0) == pytest.approx(0.25, rel=1e-12)
    assert relative_deviation("absolute", 1.0, 0.0) is None  # no relative measure of a zero
    assert relative_deviation("upper", 0.0, 1e-12) is None  # a bound is not an expected value
    assert relative_deviation("range", 1.0, [0.0, 2.0]) is None


# --- the page --------------------------------------------------------------------------------------------------

SRC_A = "exact theory: the amplification factor (source A)"
SRC_B = "the paper, Fig. 4 (source B)"
SHARED_NOTE = "a note long enough to be worth a footnote: 51 frames, 51 thermo rows, read by the float64 reader"


def _record():
    checks = [Check("first_pass", 1.001, 1.0, 0.01, SRC_A, kind="relative"),
              Check("second_pass", 2.0, 2.0, 0.1, SRC_A, kind="absolute", note=SHARED_NOTE),
              Check("bound_pass", 1e-13, 1e-12, 0.0, SRC_B, kind="upper", note=SHARED_NOTE),
              Check("late_failure", 4.9, 4.0, 0.1, SRC_B, kind="absolute")]
    rec = report_record("chain", checks, quick=True, case="chain.toml", versions={"twoview": "x"})
    rec["skipped"] = [{"name": "full_only_check", "reason": "left out of --quick (full validation only)"}]
    rec["runs"] = [{"name": "reference-rk4, dt=0.01", "engine": "reference", "integrator": "rk4", "n_particles": 8,
                    "dt": 0.01, "steps": 10240, "steps_completed": 10240, "ranks": 1, "wall_seconds": 0.9,
                    "status": "ok", "notes": []},
                   {"name": "lammps-verlet-np2", "engine": "lammps", "integrator": "verlet", "n_particles": 8,
                    "dt": 0.04, "steps": 2560, "steps_completed": 1000, "ranks": 2, "wall_seconds": 0.2,
                    "status": "interrupted", "notes": ["rk4 run as verlet"]}]
    rec["wall_seconds"] = 2.5
    return rec


def _png(path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [0, 1])
    fig.savefig(path)
    plt.close(fig)
    return path


def test_page_verdict_first_failures_before_passes_sources_once(tmp_path):
    rec = _record()
    html_text = render_html(rec, [("a caption of the figure", _png(tmp_path / "f.png"))],
                            ["a scene note", "Left out of --quick (full validation only): full_only_check."],
                            title="twoview validation: chain", advice=["use RK4"],
                            tables=[{"caption": "a table", "columns": ["n", "value"], "rows": [[8, 0.5]]}])
    page = assert_page_sound(html_text)
    assert len(page.images) == 1
    text = "".join(page.text)
    # the order a reader meets: verdict, what was run, figure, table, checks, sources, not evaluated, notes, advice
    order = ["FAILED: 1 of 4 checks failed", "Failed: late_failure", "What was run", "a caption of the figure",
             "a table", "Failed (1)", "first_pass", SRC_A, "full_only_check", "a scene note", "use RK4"]
    where = [text.index(s) for s in order]
    assert where == sorted(where), list(zip(order, where))
    # the failing check (last in the record) comes before every passing one
    checks = text[text.index("Checks"):]
    assert checks.index("late_failure") < min(checks.index(n) for n in ("first_pass", "second_pass", "bound_pass"))
    # each source once, as numbered footnotes in order of first use (the failure's source B is met first)
    assert text.count(SRC_A) == 1 and text.count(SRC_B) == 1
    assert html_text.count("href='#src-1'") == 2 and html_text.count("href='#src-2'") == 2
    assert text.index(SRC_B) < text.index(SRC_A)
    # a long note shared by two checks is written once too
    assert text.count(SHARED_NOTE) == 1
    # the runs: engine, integrator, N, dt, steps (the interrupted run: how far it got), ranks, status
    assert "1000 of 2560" in text and "lammps (2 ranks)" in text and "interrupted" in text
    # the left-out line of the notes is not repeated: the "Not evaluated" list has it
    assert "Left out of --quick" not in text


def test_headline_names_the_largest_deviation_and_the_tightest_check():
    h = headline(_record())
    # relative deviations: first_pass 0.001, second_pass 0, late_failure 0.9/4 = 0.225 (bound_pass has none)
    assert h["largest_relative_deviation"]["check"] == "late_failure"
    assert h["largest_relative_deviation"]["relative_deviation"] == pytest.approx(0.225, rel=1e-12)
    # margins: first_pass 0.001/0.01 = 0.1, second 0, bound 0.1, late_failure 0.9/0.1 = 9
    assert h["closest_to_limit"] == {"check": "late_failure", "band_used": pytest.approx(9.0, rel=1e-12)}


def _sentence(checks) -> str:
    return verdict_sentence(report_record("x", checks)["checks"])


def test_verdict_sentence_says_what_the_checks_are():
    # shock-tube's shape: equalities and upper bounds that use part of their margin. Margins by arithmetic:
    # |1.02 - 1| / (0.1 * 1) = 20 %; upper bounds value / bound: 0.30, 0.45, 0.40 of 1
    checks = [Check("eq_exact", 2.0, 2.0, 0.1, "s", kind="absolute"),
              Check("eq_close", 1.02, 1.0, 0.1, "s", kind="relative"),
              *(Check(f"bound{k}", v, 1.0, 0.0, "s", kind="upper") for k, v in enumerate((0.30, 0.45, 0.40)))]
    assert _sentence(checks) == ("all 5 checks pass: 2 equalities hold to tolerance (1 of them exactly) with at most "
                                 "20 % of their margin used; 3 upper bounds hold with at most 45 % of their margin "
                                 "used")
    # no "equals" where a value is not its expected value, and never a sentence about kinds that are absent
    assert "exactly" not in _sentence(checks[1:]) and "upper" not in _sentence(checks[:2])
    # lower bounds (bound / value: 2.5 / 5 = 50 %) and ranges (|3 - 2| / 2 = 50 %) are named as such
    assert _sentence([Check("lo", 5.0, 2.5, 0.0, "s", kind="lower"),
                      Check("r", 3.0, [0.0, 4.0], 0.0, "s", kind="range")]) == (
        "all 2 checks pass: 1 lower bound holds with 50 % of its margin used; 1 value lies in its range with 50 % "
        "of its margin used")
    assert _sentence([Check("e", 3.0, 3.0, 0.0, "s"), Check("f", 0.0, 0.0, 0.0, "s")]) == (
        "all 2 checks pass: 2 equalities hold exactly")


def test_verdict_sentence_puts_failures_first_with_how_far_beyond():
    # an upper bound exceeded by 30 %: value 1.3 / bound 1 = 130 %; an equality without a value
    checks = [Check("ok", 0.5, 1.0, 0.0, "s", kind="upper"), Check("over", 1.3, 1.0, 0.0, "s", kind="upper"),
              Check("none", None, 1.0, 0.1, "s")]
    assert _sentence(checks) == ("2 of 3 checks fail: 1 equality misses its expected value (no finite value); "
                                 "1 upper bound is exceeded (130 % of its margin used). 1 pass: 1 upper bound holds "
                                 "with 50 % of its margin used")
    assert _sentence([]) == "no check was evaluated: no evidence, not passed"


def test_page_headline_is_the_verdict_sentence():
    rec = _record()
    text = "".join(read_page(render_html(rec, [], [], title="t")).text)
    # _record: 1 of 4 fails (late_failure, |4.9 - 4| / 0.1 = 900 % of its margin)
    # a number and its per cent sign never part at a line end (a no-break space between them)
    assert "1 of 4 checks fail: 1 equality misses its expected value (900\xa0% of its margin used)." in text
    assert "equals it" not in text
    assert headline(rec)["verdict"] == verdict_sentence(rec["checks"])


def test_page_with_figures_says_how_zeros_and_equal_series_are_drawn(tmp_path):
    text = "".join(read_page(render_html(_record(), [("cap", _png(tmp_path / "f.png"))], [], title="t")).text)
    assert "marks an exact 0 (drawn at 1e-18" in text and "drawn dashed on top" in text
    assert "exact 0" not in "".join(read_page(render_html(_record(), [], [], title="t")).text)  # no figures


# --- the suite's outputs ---------------------------------------------------------------------------------------

def _suite():
    rec = _record()
    ok = report_record("sph-gas", [Check("fine", 1.0, 1.0, 0.1, "s")])
    ok["skipped"] = [{"name": "not_here", "reason": "not applicable (no such run)"}, {"name": "later", "reason": "x"}]
    return {"passed": False, "quick": True, "wall_seconds": 12.0, "n_scenes": 3, "n_checks": 5, "n_failed": 1,
            "n_skipped": 3, "n_errors": 1, "timestamp": "2026-01-01T00:00:00", "versions": {},
            "scenes": [{"scene": "chain", "verdict": "FAILED", "wall_seconds": 5.0, "report": "chain/report.html",
                        "record": rec},
                       {"scene": "sph-gas", "verdict": "passed", "wall_seconds": 2.0,
                        "report": "sph-gas/report.html", "record": ok},
                       {"scene": "md-column", "verdict": "error", "wall_seconds": 0.5, "report": None,
                        "error": "RuntimeError: boom <&>", "error_type": "RuntimeError",
                        "traceback": "Traceback ...\nRuntimeError: boom", "error_file": "md-column/error.txt",
                        "record": None}]}


def test_junit_counts_failures_skips_and_errors():
    root = ET.fromstring(junit_xml(_suite()))
    assert root.tag == "testsuites"
    # chain: 4 checks + 1 skipped, 1 failure; sph-gas: 1 check + 2 skipped; md-column: one testcase with an error
    expect = {"chain": (5, 1, 0, 1), "sph-gas": (3, 0, 0, 2), "md-column": (1, 0, 1, 0)}
    for ts in root.findall("testsuite"):
        counts = tuple(int(ts.get(k)) for k in ("tests", "failures", "errors", "skipped"))
        assert counts == expect[ts.get("name")]
        cases = ts.findall("testcase")
        assert len(cases) == counts[0] and all(c.get("classname") == ts.get("name") for c in cases)
        assert len([c for c in cases if c.find("failure") is not None]) == counts[1]
        assert len([c for c in cases if c.find("error") is not None]) == counts[2]
        assert len([c for c in cases if c.find("skipped") is not None]) == counts[3]
    assert tuple(int(root.get(k)) for k in ("tests", "failures", "errors", "skipped")) == (9, 1, 1, 3)
    fail = root.find("testsuite[@name='chain']/testcase[@name='late_failure']/failure")
    assert fail.get("message") == ("value 4.9, expected 4 (|value - 4| <= 0.1), tolerance 0.1; "
                                   "source the paper, Fig. 4 (source B)")
    err = root.find("testsuite[@name='md-column']/testcase/error")
    assert err.get("message") == "RuntimeError: boom <&>" and "Traceback" in err.text


def test_failure_message_of_a_range():
    c = Check("r", 5.0, [1.0, 2.0], 0.0, "src", kind="range").as_dict()
    assert failure_message(c) == "value 5, expected [1, 2] (1 <= value <= 2), tolerance 0; source src"


def test_index_has_one_line_per_scene_and_parses():
    html_text = render_index(_suite())
    page = read_page(html_text)
    text = "".join(page.text)
    assert "FAILED: 2 of 3 scenes did not pass" in text
    assert "5 checks, 4 passed, 1 failed" in text
    rows = re.findall(r"<tr class='[^']*'><td><b>([^<]+)</b></td><td class='[^']*'>([^<]+)</td>"
                      r"<td class='num'>([^<]+)</td>", html_text)
    assert rows == [("chain", "FAILED", "3 of 4"), ("sph-gas", "passed", "1 of 1"), ("md-column", "error", "—")]
    assert set(page.links) == {"junit.xml", "suite.json", "chain/report.html", "sph-gas/report.html",
                               "md-column/error.txt"}
    assert "RuntimeError: boom &lt;&amp;&gt;" in html_text  # the error's text escaped
    # a scene that passed says what its checks show: sph-gas's one equality, |1 - 1| = 0 exactly
    assert "the one check passes: 1 equality holds exactly" in text


def test_junit_testcase_times_share_the_scene_time():
    # a scene of 10 s: run a (4 s) measured by checks 1 and 2, run b (3 s) by check 2 only, evaluations 0.1 s each;
    # the rest, 10 - (7 + 0.2) = 2.8 s, shared evenly: check 1 gets 0.1 + 2 + 1.4 = 3.5, check 2 0.1 + 2 + 3 + 1.4
    rec = report_record("s", [Check("one", 1.0, 1.0, 0.1, "src"), Check("two", 1.0, 1.0, 0.1, "src")])
    rec["checks"][0] |= {"seconds": 0.1, "runs": ["a"]}
    rec["checks"][1] |= {"seconds": 0.1, "runs": ["a", "b"]}
    rec["runs"] = [{"name": "a", "wall_seconds": 4.0}, {"name": "b", "wall_seconds": 3.0}]
    rec["skipped"] = [{"name": "later", "reason": "left out of --quick (full validation only)"}]
    entry = {"scene": "s", "verdict": "passed", "wall_seconds": 10.0, "report": None, "record": rec}
    checks, skipped, lone = scene_time_shares(entry)
    assert checks == [pytest.approx(3.5, rel=1e-12), pytest.approx(6.5, rel=1e-12)] and skipped == [0.0]
    root = ET.fromstring(junit_xml({"wall_seconds": 11.0, "scenes": [entry]}))
    times = [float(tc.get("time")) for tc in root.iter("testcase")]
    assert times == [3.5, 6.5, 0.0]
    assert sum(times) == pytest.approx(float(root.find("testsuite").get("time")), abs=1e-3)
    assert float(root.get("time")) == 11.0


def test_junit_times_sum_to_each_scene_and_an_error_carries_its_scene_time():
    root = ET.fromstring(junit_xml(_suite()))
    # _suite: chain 5.0 s, sph-gas 2.0 s, md-column (error) 0.5 s; the suite 12.0 s
    for ts in root.findall("testsuite"):
        total = sum(float(tc.get("time")) for tc in ts.findall("testcase"))
        assert total == pytest.approx(float(ts.get("time")), abs=2e-3), ts.get("name")
    assert float(root.find("testsuite[@name='md-column']/testcase").get("time")) == 0.5
    assert float(root.get("time")) == 12.0
