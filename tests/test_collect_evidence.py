"""`twoview collect` believes only what it can verify: the deck files against deck.json, and how LAMMPS ran
(ranks, threads, loop times, errors, copies) from log.lammps."""

import hashlib
import json
import re
import shutil
import subprocess
import sys

import pytest

from twoview.engines.lammps.loader import executable
from twoview.engines.lammps.log_record import LogRecord, read_log
from twoview.errors import InputError
from twoview.workflows.collect import collect, run_problem


def twoview(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "twoview", *args], capture_output=True, text=True, cwd=cwd,
                          stdin=subprocess.DEVNULL, timeout=300)


def lmp(folder, *args, np=1):
    cmd = [executable("lmp"), *args, "-in", "in.lmp"]
    if np > 1:
        cmd = [executable("mpiexec"), "-np", str(np), *cmd]
    return subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=120,
                          env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})


@pytest.fixture(scope="module")
def fresh_deck(tmp_path_factory):
    """A new copy of one chain deck (8 particles, 256 steps) each call, as `twoview deck` wrote it."""
    base = tmp_path_factory.mktemp("deck") / "chain"
    r = twoview("deck", "chain", "--integrator", "verlet", "--dt", "0.04", "--steps", "256", "-o", str(base))
    assert r.returncode == 0, r.stderr
    count = [0]

    def make(name=None):
        count[0] += 1
        d = base.parent / (name or f"copy{count[0]}")
        shutil.copytree(base, d)
        return d
    return make


def loop_times(log_text):
    # LAMMPS's own loop summary lines, read here with a pattern of the test's own
    return [float(m) for m in re.findall(r"Loop time of (\S+) on", log_text)]


# ------------------------------------------------------------------------ what ran, from log.lammps


def test_collect_records_two_mpi_ranks_and_float_loop_time(fresh_deck):
    d = fresh_deck()
    assert lmp(d, np=2).returncode == 0
    r = twoview("collect", str(d), "--expect-ranks", "2")
    s = json.loads((d / "summary.json").read_text())
    assert r.returncode == 0 and s["status"] == "ok", r.stderr
    assert (s["ranks"], s["threads"], s["expected_ranks"]) == (2, 1, 2)  # mpiexec -np 2, no OpenMP package
    times = loop_times((d / "log.lammps").read_text())
    assert len(times) == 1 and isinstance(s["wall_seconds"], float)
    assert s["wall_seconds"] == times[0]  # the deck's one run command: its loop time, not whole seconds


def test_collect_records_openmp_threads(fresh_deck):
    d = fresh_deck()
    assert lmp(d, "-sf", "omp", "-pk", "omp", "2").returncode == 0
    s = collect(d)
    assert s["status"] == "ok", s["message"]
    assert (s["ranks"], s["threads"]) == (1, 2)  # one process, -pk omp 2


def test_two_one_rank_copies_are_an_error_when_two_ranks_were_expected(fresh_deck):
    # two independent lmp in one folder: what srun without --mpi=pmi2 starts for --ntasks=2
    d = fresh_deck()
    procs = [subprocess.Popen([executable("lmp"), "-in", "in.lmp"], cwd=d, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, env={"OMP_NUM_THREADS": "1"}) for _ in range(2)]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    r = twoview("collect", str(d), "--expect-ranks", "2")
    s = json.loads((d / "summary.json").read_text())
    assert r.returncode == 1 and s["status"] == "error"
    assert "1 MPI rank(s), not the 2 expected" in s["message"] and "--mpi=pmi2" in s["message"]
    assert s["message"] in r.stderr


def test_a_log_of_two_lammps_processes_is_an_error_without_expect_ranks(fresh_deck):
    d = fresh_deck()
    assert lmp(d).returncode == 0
    text = (d / "log.lammps").read_text()
    (d / "log.lammps").write_text(text + text)  # two banners, two loop summaries for one run command
    s = collect(d)
    assert s["status"] == "error"
    assert "2 LAMMPS banner(s), 2 loop summaries for the deck's 1 run command(s)" in s["message"]


def test_lammps_error_text_is_the_status_message(fresh_deck):
    d = fresh_deck()
    assert lmp(d, "-sf", "intel").returncode != 0  # the wheel has no INTEL package
    r = twoview("collect", str(d))
    s = json.loads((d / "summary.json").read_text())
    assert r.returncode == 1 and s["status"] == "error"
    assert s["message"] == "LAMMPS stopped with ERROR: Using suffix intel without INTEL package installed"
    assert "lacks thermo.csv" not in r.stderr


def test_a_deck_that_never_ran_says_so_and_writes_nothing(fresh_deck):
    d = fresh_deck()
    r = twoview("collect", str(d))
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1
    assert "no log.lammps and no thermo.csv: LAMMPS has not run there" in r.stderr
    assert not (d / "summary.json").exists()


def test_rank_problems_by_case():
    one = dict(threads={1}, loop_seconds=[0.1], loop_steps=[10], finished=1)
    sound = LogRecord(banners=1, ranks={2}, **one)
    assert run_problem(sound, 1, 2) == "" and run_problem(sound, 1, None) == ""
    assert "2 MPI rank(s), not the 3 expected" in run_problem(sound, 1, 3)
    # a deck of two run commands prints two loop summaries: sound; three for two is a second copy
    assert run_problem(LogRecord(banners=1, ranks={2}, threads={1}, loop_seconds=[0.1, 0.2], finished=1), 2, 2) == ""
    assert "3 loop summaries" in run_problem(
        LogRecord(banners=1, ranks={2}, threads={1}, loop_seconds=[0.1] * 3, finished=1), 2, 2)
    # a second banner or a second end alone is a second copy, whatever the loop summaries say
    assert "2 LAMMPS banner(s)" in run_problem(LogRecord(banners=2, ranks={2}, **one), 1, 2)
    assert "and 2 end(s)" in run_problem(LogRecord(banners=1, ranks={2}, **{**one, "finished": 2}), 1, None)
    assert "1 and 2 MPI ranks" in run_problem(LogRecord(banners=1, ranks={1, 2}, **one), 1, None)
    # a finished log that states no processor grid cannot show the expected ranks
    assert "no rank count" in run_problem(LogRecord(banners=1, ranks=set(), **one), 1, 2)


def test_log_reader_on_lammps_lines(tmp_path):
    # the lines as LAMMPS 22 Jul 2025 writes them (copied from a 2-rank x 3-thread run's layout)
    (tmp_path / "log.lammps").write_text(
        "LAMMPS (22 Jul 2025 - Update 4)\n  using 1 OpenMP thread(s) per MPI task\nset 3 OpenMP thread(s) per MPI "
        "task\n  1 by 2 by 1 MPI processor grid\nLoop time of 1.5 on 6 procs for 10 steps with 8 atoms\n\n"
        "99.0% CPU use with 2 MPI tasks x 3 OpenMP threads\nLoop time of 0.25 on 6 procs for 5 steps with 8 atoms\n"
        "99.0% CPU use with 2 MPI tasks x 3 OpenMP threads\n"
        "ERROR on proc 1: Lost atoms: original 8 current 7 (src/thermo.cpp:494)\nTotal wall time: 0:00:02\n")
    rec = read_log(tmp_path / "log.lammps")
    assert (rec.rank_count, rec.thread_count, rec.banners, rec.finished) == (2, 3, 1, 1)
    assert rec.loop_seconds == [1.5, 0.25] and rec.loop_steps == [10, 5]
    assert rec.errors == ["Lost atoms: original 8 current 7"]


def test_expect_ranks_is_a_whole_positive_number(fresh_deck):
    d = fresh_deck()
    for bad in (0, -1, True, 2.0, "2"):
        with pytest.raises(InputError, match="expect_ranks"):
            collect(d, expect_ranks=bad)
    r = twoview("collect", str(d), "--expect-ranks", "two")
    assert r.returncode == 2 and not (d / "summary.json").exists()


# ------------------------------------------------------------------------ the deck files, against deck.json


def test_deck_json_records_every_file_lammps_reads(tmp_path):
    d = tmp_path / "t"
    r = twoview("deck", "chain", "--set", "lammps.potential=table", "-o", str(d))
    assert r.returncode == 0, r.stderr
    m = json.loads((d / "deck.json").read_text())
    assert m["format"] == "twoview deck" and m["twoview"]
    assert sorted(m["files"]) == ["bond1.table", "data.lmp", "in.lmp", "scene.toml"]
    for name, rec in m["files"].items():
        body = (d / name).read_bytes()
        assert rec == {"sha256": hashlib.sha256(body).hexdigest(), "bytes": len(body)}


def test_an_edited_scene_after_the_run_is_refused(fresh_deck):
    d = fresh_deck()
    assert lmp(d).returncode == 0
    text = (d / "scene.toml").read_text()
    assert re.search(r"^spring = ", text, re.M)
    (d / "scene.toml").write_text(re.sub(r"^spring = .*$", "spring = 2.0", text, flags=re.M))
    r = twoview("collect", str(d))
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1
    assert "scene.toml differs from the file `twoview deck` wrote" in r.stderr
    assert not (d / "summary.json").exists()


@pytest.mark.parametrize("damage", ["in.lmp edited", "data.lmp removed", "no manifest", "manifest escapes",
                                    "manifest not json", "bytes as text"])
def test_deck_files_that_do_not_match_the_manifest_are_refused(fresh_deck, damage):
    d = fresh_deck()
    assert lmp(d).returncode == 0
    m = json.loads((d / "deck.json").read_text())
    if damage == "in.lmp edited":
        (d / "in.lmp").write_text((d / "in.lmp").read_text().replace("timestep 0.04", "timestep 0.05"))
        want = "in.lmp differs"
    elif damage == "data.lmp removed":
        (d / "data.lmp").unlink()
        want = "data.lmp is missing"
    elif damage == "no manifest":
        (d / "deck.json").unlink()
        want = "has no deck.json"
    elif damage == "manifest escapes":
        m["files"]["../../../../etc/passwd"] = {"sha256": "0" * 64, "bytes": 1}
        (d / "deck.json").write_text(json.dumps(m))
        want = "which is not a file of the deck folder"
    elif damage == "manifest not json":
        (d / "deck.json").write_text("{")
        want = "cannot be read as a deck manifest"
    else:
        m["files"]["in.lmp"]["bytes"] = str(m["files"]["in.lmp"]["bytes"])
        (d / "deck.json").write_text(json.dumps(m))
        want = "bytes of 'in.lmp' must be an integer, got '"
    r = twoview("collect", str(d))
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1 and want in r.stderr, r.stderr
    assert not (d / "summary.json").exists()


def test_a_deck_of_two_run_commands_sums_their_loop_times(tmp_path):
    # the md-column's kinetic-energy control ends at step 10 (equilibration 0.1 / dt 0.01): two run commands,
    # two loop summaries, one LAMMPS run
    d = tmp_path / "md"
    r = twoview("deck", "md-column", "--set", "n=200", "--set", "width=10", "--set", "equilibration=0.1",
                "--set", "collapse=0.1", "--steps", "30", "-o", str(d))
    assert r.returncode == 0, r.stderr
    assert lmp(d).returncode == 0
    s = collect(d, expect_ranks=1)
    assert s["status"] == "ok", s["message"]
    times = loop_times((d / "log.lammps").read_text())
    assert len(times) == 2 and s["wall_seconds"] == pytest.approx(times[0] + times[1], rel=1e-15)
