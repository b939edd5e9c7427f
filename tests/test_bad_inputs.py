"""A corpus of bad inputs: CLI values, --set values, scene files, output paths, damaged run directories.

Each must be refused with exit code 2 and one line on stderr ("twoview: error: ..."), without a traceback,
without writing the output and without touching the run directories it reads."""

import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from twoview.cli import main
from twoview.trajio import write_frame

RUN = ["run", "chain", "--engine", "reference"]

CLI_VALUES = {
    # timestep, duration, steps, output intervals
    **{f"dt={v}": RUN + ["--dt", v] for v in ("0", "-1", "nan", "inf", "abc", "", "1e-320", "1e308")},
    **{f"time={v}": RUN + ["--time", v] for v in ("0", "-5", "nan", "inf", "x", "1e308")},
    **{f"steps={v}": RUN + ["--steps", v] for v in ("0", "-3", "2.5", "abc", "1000000000000")},
    "time-and-steps": RUN + ["--time", "1", "--steps", "10"],
    **{f"thermo-every={v}": RUN + ["--thermo-every", v] for v in ("0", "-1", "x", "100000000000000000000000")},
    **{f"dump-every={v}": RUN + ["--dump-every", v] for v in ("0", "1e21", "1000000000000000000000")},
    **{f"np={v}": ["run", "chain", "--engine", "lammps", "--np", v] for v in ("0", "-2", "abc", "2.5", "999")},
    "np-reference": RUN + ["--np", "2"],
    "integrator": RUN + ["--integrator", "leapfrog"],
    "engine": ["run", "chain", "--engine", "gromacs"],
    "no-engine": ["run", "chain"],
    "unknown-scene": ["run", "nosuchscene", "--engine", "reference"],
    "unknown-option": RUN + ["--frobnicate"],
    # --set
    **{f"set-{v}": RUN + ["--set", v] for v in (
        "foo=1", "n", "=3", "n=abc", "n=-5", "n=2.5", "n=0", "n=1000000000", "mode=99", "mode=abc",
        "mode=0", "amplitude=nan", "amplitude=inf", "amplitude=-1", "spacing=0", "spring=-1", "mass=0", "n=1",
        "lammps.potential=foo", "lammps.table_points=0", "lammps.table_points=1000000000", "lammps.nope=1",
        "run.dt=0", "title=a\nb", "title=" + "x" * 5000, "integrator=euler", "n=1e3", "n=true")},
    **{f"fe-set-{v}": ["run", "free-expansion", "--engine", "reference", "--set", v] for v in (
        "n=17", "n=16", "h=0", "h=1e-300", "h=1e300", "rho0=-1", "rho0=0", "seed=-1", "energy_per_particle=nan",
        "n=100000000", "lammps.table_style=cubic", "lammps.table_spacing=log", "lammps.table_inner=-1")},
    **{f"column-set-{v}": ["run", "md-column", "--engine", "reference", "--set", v] for v in (
        "n=205", "width=0", "width=1", "g=-1", "kT=0", "control=foo", "tau=0", "equilibration=0", "collapse=-1",
        "n=1000000000", "equilibration=1e300")},
    **{f"spam-set-{v}": ["run", "spam-free-expansion", "--engine", "reference", "--set", v] for v in (
        "xsph=-1", "eos=foo", "density=foo", "start=foo", "xsph_mean=median", "n=20")},
    **{f"gas-set-{v}": ["run", "sph-gas", "--engine", "reference", "--set", v] for v in (
        "n=15", "jitter=0.9", "eos=foo", "blast=0.5", "viscosity=-1", "c0=0", "e0=0", "h=0")},
    **{f"collision-set-{v}": ["run", "collision", "--engine", "reference", "--set", v] for v in (
        "potential=foo", "box=1", "speed=nan", "n=3")},
    # analysis options
    **{f"fields-{k}": ["fields", "@RUN", *v] for k, v in {
        "grid0": ["--grid", "0"], "grid-huge": ["--grid", "100000"], "times-nan": ["--times", "nan"],
        "times-neg": ["--times", "-1"], "h0": ["--h", "0"], "h-huge": ["--h", "1e9"],
        "times-x": ["--times", "a,b"]}.items()},
    **{f"entropy-{k}": ["entropy", "@RUN", *v] for k, v in {
        "every0": ["--every", "0"], "h0": ["--h", "-1"], "h-huge": ["--h", "1e9"]}.items()},
    "column-times": ["column", "@RUN", "--times", "inf"],
    # studies and validation
    **{f"study-{k}": ["study", *v] for k, v in {
        "dt-empty": ["timestep", "chain", "--dt", ""], "dt-zero": ["timestep", "chain", "--dt", "0,0.1"],
        "dt-text": ["timestep", "chain", "--dt", "a"], "sizes-n0": ["sizes", "free-expansion", "--n", "0"],
        "sizes-square": ["sizes", "free-expansion", "--n", "1000"],
        "scaling-ranks0": ["scaling", "chain", "--n", "64", "--ranks", "0"],
        "table-points0": ["table", "chain", "--points", "0"], "table-tol": ["table", "chain", "--tolerance", "-1"],
        "stability-runs0": ["stability", "chain", "--runs", "0"], "unknown": ["frobnicate", "chain"],
        "scaling-n-huge": ["scaling", "chain", "--n", "100000000000"]}.items()},
    "validate-unknown": ["validate", "nosuchscene"],
    "validate-no-cases": ["validate", "collision"],
    "validate-set": ["validate", "chain", "--set", "n=abc"],
}

SCENE_FILES = {
    "n-string": 'scene = "chain"\n[parameters]\nn = "8"\n',
    "n-float": 'scene = "chain"\n[parameters]\nn = 8.5\n',
    "n-bool": 'scene = "chain"\n[parameters]\nn = true\n',
    "unknown-top": 'scene = "chain"\nfrobnicate = 1\n',
    "unknown-param": 'scene = "chain"\n[parameters]\nwobble = 1\n',
    "time-and-steps": 'scene = "chain"\n[run]\ntime = 10.0\nsteps = 100\n',
    "dt-negative": 'scene = "chain"\n[run]\ndt = -0.1\n',
    "dt-string": 'scene = "chain"\n[run]\ndt = "0.1"\n',
    "dt-zero": 'scene = "chain"\n[run]\ndt = 0.0\n',
    "integrator-number": 'scene = "chain"\n[run]\nintegrator = 5\n',
    "run-unknown": 'scene = "chain"\n[run]\nwarp = 9\n',
    "output-zero": 'scene = "chain"\n[output]\nthermo_every = 0\n',
    "output-float": 'scene = "chain"\n[output]\ndump_every = 2.5\n',
    "syntax": 'scene = "chain"\n[parameters\nn = 8\n',
    "no-scene": '[parameters]\nn = 8\n',
    "scene-unknown": 'scene = "nope"\n',
    "scene-number": 'scene = 3\n',
    "empty": '',
    "binary": b'\x00\xff\xfe\x89PNG\x00\x00',
    "parameters-not-table": 'scene = "chain"\nparameters = 3\n',
    "lammps-unknown": 'scene = "chain"\n[lammps]\nflavour = "x"\n',
    "title-control": 'scene = "chain"\ntitle = "a\\u0007b"\n',
    "title-long": 'scene = "chain"\ntitle = "' + "y" * 5000 + '"\n',
    "mode-list": 'scene = "chain"\n[parameters]\nmode = [1, 2]\n',
    "time-inf": 'scene = "chain"\n[run]\ntime = inf\n',
    "time-nan": 'scene = "chain"\n[run]\ntime = nan\n',
}
# the short files above also lack parameters: the same wrong types in an otherwise complete chain.toml
CHAIN_TOML = (Path(__file__).resolve().parents[1] / "inputs" / "chain.toml").read_text()
SCENE_FILES.update({f"whole-{k}": CHAIN_TOML.replace(a, b, 1) for k, (a, b) in {
    "n-string": ("n = 8 ", 'n = "8" '), "n-float": ("n = 8 ", "n = 8.5 "), "n-bool": ("n = 8 ", "n = true "),
    "dt-string": ("dt = 0.01", 'dt = "0.01"'), "time-and-steps": ("time = 102.4", "time = 102.4\nsteps = 100"),
    "spring-bool": ("spring = 1.0", "spring = true"), "dump-float": ("dump_every = 10", "dump_every = 10.0"),
    "lammps-string": ("[run]", '[lammps]\ntable_points = "100"\n[run]')}.items()})


def write_good_run(path: Path) -> Path:
    """A small, complete, hand-written 2D run directory (periodic 16 x 16 box, 64 particles, 3 frames)."""
    path.mkdir(parents=True)
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 16, (64, 2))
    with (path / "traj.dump").open("w") as fh:
        for step in (0, 10, 20):
            write_frame(fh, step, [0, 0, -0.5], [16, 16, 0.5], (True, True, True), np.arange(1, 65),
                        np.where(np.arange(64) < 32, 1, 2), x, rng.normal(size=(64, 2)))
    rows = "".join(f"{s},{s * 0.1!r},64.0,10.0,74.0\n" for s in (0, 10, 20))
    (path / "thermo.csv").write_text("step,time,ke,pe,etotal\n" + rows)
    (path / "summary.json").write_text(json.dumps({"dt": 0.1, "n_particles": 64, "steps": 20, "status": "ok",
                                                   "scene": "free-expansion", "engine": "reference",
                                                   "integrator": "verlet", "energy": {"scale": 74.0},
                                                   "parameters": {"h": 3.0}}))
    return path


def cut_dump(p: Path):
    text = (p / "traj.dump").read_text()
    (p / "traj.dump").write_text(text[: int(len(text) * 0.8)])


DAMAGES = {
    "summary-binary": lambda p: (p / "summary.json").write_bytes(b"\x00\xff\x89garbage"),
    "summary-array": lambda p: (p / "summary.json").write_text("[1, 2]"),
    "summary-dt-string": lambda p: (p / "summary.json").write_text(json.dumps({"dt": "fast", "n_particles": 64})),
    "summary-missing": lambda p: (p / "summary.json").unlink(),
    "dump-cut": cut_dump,
    "dump-missing": lambda p: (p / "traj.dump").unlink(),
    "dump-empty": lambda p: (p / "traj.dump").write_text(""),
    "thermo-header-only": lambda p: (p / "thermo.csv").write_text("step,time,ke,pe,etotal\n"),
    "thermo-garbage": lambda p: (p / "thermo.csv").write_text("step,time,ke,pe,etotal\n0,0,a,b,c\n"),
    "not-a-dir": lambda p: (shutil.rmtree(p), p.write_text("x")),
}
READERS = {
    "compare": lambda d, good, out: ["compare", str(d), str(good), "-o", out],
    "fields": lambda d, good, out: ["fields", str(d), "--grid", "8", "--h", "3", "-o", out],
    "entropy": lambda d, good, out: ["entropy", str(d), "--h", "3", "-o", out],
    "partition": lambda d, good, out: ["partition", str(d), "-o", out],
    "interpenetration": lambda d, good, out: ["interpenetration", str(d), "-o", out],
}


def snapshot(root: Path) -> dict:
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def refused(argv, capsys, tmp_path, out):
    before = snapshot(tmp_path)
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse
        rc = e.code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, f"exit {rc}: {err}"
    assert len(lines) == 1 and lines[0].startswith("twoview: error: "), err
    assert "Traceback" not in err
    assert not Path(out).exists(), "the output was written"
    assert snapshot(tmp_path) == before, "files were written or changed"
    return lines[0]


@pytest.mark.parametrize("case", CLI_VALUES)
def test_bad_cli_value(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = list(CLI_VALUES[case])
    if "@RUN" in argv:
        good = write_good_run(tmp_path / "good")
        argv[argv.index("@RUN")] = str(good)
    out = str(tmp_path / "out")
    argv += ["-o", out]
    refused(argv, capsys, tmp_path, out)


@pytest.mark.parametrize("case", SCENE_FILES)
def test_bad_scene_file(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    f = tmp_path / "scene.toml"
    body = SCENE_FILES[case]
    f.write_bytes(body if isinstance(body, bytes) else body.encode())
    refused(["run", str(f), "--engine", "reference", "-o", str(tmp_path / "out")], capsys, tmp_path,
            tmp_path / "out")


# what each reader reads: damage to a file it does not read is no reason to refuse
READS = {"compare": ("summary", "dump", "thermo", "not"), "fields": ("summary", "dump", "not"),
         "entropy": ("summary", "dump", "not"), "partition": ("summary", "thermo", "not"),
         "interpenetration": ("summary", "dump", "not")}


@pytest.mark.parametrize("damage", DAMAGES)
@pytest.mark.parametrize("reader", READERS)
def test_damaged_run_directory(reader, damage, tmp_path, capsys, monkeypatch):
    if not damage.startswith(READS[reader]):
        pytest.skip(f"{reader} does not read what {damage} damages")
    monkeypatch.chdir(tmp_path)
    good = write_good_run(tmp_path / "good")
    bad = write_good_run(tmp_path / "bad")
    DAMAGES[damage](bad)
    out = str(tmp_path / "out")
    refused(READERS[reader](bad, good, out), capsys, tmp_path, out)


OUTPUTS = {
    "under-a-file": lambda t: (t / "afile").write_text("x") and str(t / "afile" / "out"),
    "is-a-file": lambda t: (t / "afile").write_text("x") and str(t / "afile"),
    "non-empty-dir": lambda t: ((t / "full").mkdir(), (t / "full" / "keep.txt").write_text("x"))
    and str(t / "full"),
    "name-too-long": lambda t: str(t / ("n" * 300)),
    "in-proc": lambda t: "/proc/twoview-test-out",
    "empty": lambda t: "",
    "previous-run": lambda t: (write_good_run(t / "prev"), str(t / "prev"))[1],
}


@pytest.mark.parametrize("case", OUTPUTS)
@pytest.mark.parametrize("command", ["run", "deck", "validate"])
def test_bad_output_path(case, command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = OUTPUTS[case](tmp_path)
    argv = {"run": RUN + ["--time", "1"], "deck": ["deck", "chain"], "validate": ["validate", "chain"]}[command]
    before = snapshot(tmp_path)
    try:
        rc = main(argv + ["-o", out])
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and err.startswith("twoview: error: "), err
    assert snapshot(tmp_path) == before
    assert not list(tmp_path.glob(".*.partial-*")) and not list(tmp_path.glob(".*.lock"))


def test_the_corpus_is_large():
    damaged = sum(d.startswith(READS[r]) for d in DAMAGES for r in READERS)
    n = len(CLI_VALUES) + len(SCENE_FILES) + damaged + len(OUTPUTS) * 3
    assert n >= 150, n
    assert os.cpu_count() is not None


def test_a_full_disk_is_one_line(tmp_path, capsys, monkeypatch):
    # writing the trajectory fails as on a full disk (ENOSPC): one line, exit 2, the staging removed
    import errno

    import twoview.engines.reference.engine as ref

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "o" / "traj.dump"))

    monkeypatch.setattr(ref, "write_frame", full)
    monkeypatch.chdir(tmp_path)
    rc = main(RUN + ["--time", "1", "-q", "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("twoview: error: No space left on device: ") and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def nan_run(path: Path) -> Path:
    """A run whose last thermo row and frame are non-finite, as an unstable run leaves them."""
    write_good_run(path)
    th = (path / "thermo.csv").read_text().splitlines()
    th[-1] = "20,2.0,nan,nan,nan"
    (path / "thermo.csv").write_text("\n".join(th) + "\n")
    text = (path / "traj.dump").read_text()
    i = text.rindex("ITEM: ATOMS")
    head, body = text[:i], text[i:].splitlines()
    body[1] = " ".join(body[1].split()[:2] + ["nan"] * 6)
    (path / "traj.dump").write_text(head + "\n".join(body) + "\n")
    return path


@pytest.mark.parametrize("reader", ["partition", "interpenetration", "fields", "entropy"])
def test_no_nan_is_reported_as_a_result(reader, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = nan_run(tmp_path / "bad")
    out = str(tmp_path / "out")
    argv = {"partition": ["partition", str(bad)], "interpenetration": ["interpenetration", str(bad)],
            "fields": ["fields", str(bad), "--grid", "8", "--h", "3"], "entropy": ["entropy", str(bad), "--h", "3"]}
    line = refused(argv[reader] + ["-o", out], capsys, tmp_path, out)
    assert "non-finite" in line or "finite" in line
