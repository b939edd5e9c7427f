"""Run directories read by OVITO, ASE and MDAnalysis, against twoview's own float64 reader (twoview.trajio).

Every scene runs small and briefly on both engines (the whole file takes a few seconds); each installed reader
then reads traj.dump (and LAMMPS's data.lmp, whose "Atoms # style" covers the styles atomic, bond, sph and
smd), and what it gives - frames, steps, ids, types, box, positions, velocities, the further columns - is
compared with iter_frames to the reader's own precision.  A reader that is not installed skips its tests.
"""

import subprocess
import sys
import warnings

import numpy as np
import pytest

from twoview.engines.lammps.loader import executable
from twoview.errors import ReadError
from twoview.scenes import load_scene
from twoview.trajio import column_label, column_name, frame_steps, iter_frames, open_universe, write_frame
from twoview.workflows.run import run_scene

# small versions of every built-in scene (640 particles at most: the spam-column, whose n has that minimum)
SMALL = {
    "chain": [],
    "collision": [],
    "free-expansion": ["n=64", "h=1.5"],
    "heat-conduction": ["nx=12"],
    "md-column": ["n=40", "width=4", "equilibration=0.2", "collapse=0.2"],
    "penetration": ["half_width=10", "thickness=2", "spacing=1", "ball_radius=2", "gap=0.05"],
    "shock-tube": ["x_min=-6", "x_max=7"],
    "solid-block": ["case=uniaxial", "size=24", "width=3"],
    "spam-column": ["equilibration=1", "collapse=1"],
    "spam-free-expansion": ["n=64", "h=1.5"],
    "sph-gas": ["n=64"],
}
# 7 steps, a frame every 3: frames 0, 3, 6 and the last step's 7, which LAMMPS appends with write_dump
RUN = {"steps": 7, "dump_every": 3, "thermo_every": 3, "integrator": "verlet"}
RUNS = [pytest.param(engine, s, id=f"{engine}-{s}") for engine in ("reference", "lammps") for s in SMALL]
LAMMPS_RUNS = [p for p in RUNS if p.values[0] == "lammps"]

EPS64 = np.finfo(np.float64).eps
EPS32 = float(np.finfo(np.float32).eps)  # 2^-23: twice the relative rounding error of a float32


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """(engine, scene) -> (run directory, dt, twoview's frames), each run made once when a test first needs it."""
    root, cache = tmp_path_factory.mktemp("readers"), {}

    def get(engine, name):
        if (engine, name) not in cache:
            scene = load_scene(name, SMALL[name], RUN)
            out = root / f"{engine}-{name}"
            assert run_scene(scene, out, engine, progress=False)["status"] == "ok"
            cache[engine, name] = out, scene.run.dt, list(iter_frames(out / "traj.dump"))
        return cache[engine, name]

    return get


def extra_columns(frame) -> list[str]:
    return [c for c in frame.columns if c not in ("x", "y", "z", "vx", "vy", "vz")]


def within_ulps(got, want, ulps):
    """|got - want| <= ulps units in the last place of want (elementwise; exact where want is 0)."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    assert got.shape == want.shape
    bad = np.abs(got - want) > ulps * np.spacing(np.abs(want))
    assert not bad.any(), f"{bad.sum()} values beyond {ulps} ulp, worst {np.max(np.abs(got - want)):.3g}"


@pytest.mark.parametrize("engine,name", RUNS)
def test_run_directory_frames_and_labels(made, engine, name):
    """Every frame of the steps asked for, the further columns labelled d_ and read back by their names."""
    run, _, frames = made(engine, name)
    assert [f.step for f in frames] == [0, 3, 6, 7] == frame_steps(run / "traj.dump").tolist()
    header = next(ln for ln in (run / "traj.dump").open() if ln.startswith("ITEM: ATOMS")).split()[2:]
    extras = header[8:]
    assert header[:8] == ["id", "type", "x", "y", "z", "vx", "vy", "vz"]
    assert all(c.startswith("d_") for c in extras) and [column_name(c) for c in extras] == extra_columns(frames[0])
    expected = {"penetration": ["ep", "sxx", "syy", "szz", "sxy", "seq"],
                "solid-block": ["ep", "sxx", "syy", "szz", "sxy", "seq"]}
    smooth = {"heat-conduction", "shock-tube", "spam-free-expansion", "sph-gas"} | (
        {"spam-column"} if engine == "reference" else set())  # LAMMPS's surface-energy route dumps neither
    want = expected.get(name, ["rho", "e"] if name in smooth else [])
    assert extra_columns(frames[0]) == want
    # every scene is 2D (the chain 1D) in a dump's 3D box: z = 0 throughout
    assert all(np.all(f.columns["z"] == 0.0) and np.all(f.columns["vz"] == 0.0) for f in frames)


# --------------------------------------------------------------------------------------------------- OVITO

@pytest.mark.parametrize("engine,name", RUNS)
def test_ovito_reads_the_dump(made, engine, name):
    import_file = pytest.importorskip("ovito.io").import_file
    run, _, frames = made(engine, name)
    pipeline = import_file(str(run / "traj.dump"))
    assert pipeline.source.num_frames == len(frames)
    for k, f in enumerate(frames):
        data = pipeline.compute(k)
        p = data.particles
        assert data.attributes["Timestep"] == f.step
        order = np.argsort(np.asarray(p.identifiers))
        assert np.array_equal(np.asarray(p.identifiers)[order], f.ids)
        assert np.array_equal(np.asarray(p.particle_types)[order], f.types)
        # OVITO's number parser is not correctly rounded: measured 2 ulp at most, allowed 4
        within_ulps(np.asarray(p.positions)[order], f.x, 4)
        within_ulps(np.asarray(p.velocities)[order], f.v, 4)
        within_ulps(np.asarray(data.cell[:, 3]), f.lo, 4)  # the cell's origin is the box's lo
        within_ulps(np.diag(np.asarray(data.cell[:, :3])), f.hi - f.lo, 4)
        assert tuple(data.cell.pbc) == f.periodic
        for c in extra_columns(f):  # kept as user properties under the dump's labels
            within_ulps(np.asarray(p[column_label(c)])[order], f.columns[c], 4)


@pytest.mark.parametrize("engine,name", LAMMPS_RUNS)
def test_ovito_reads_every_data_file_style_by_its_hint(made, engine, name):
    """OVITO takes the column layout from the "Atoms # style" comment: the data file's state is LAMMPS's
    first frame."""
    import_file = pytest.importorskip("ovito.io").import_file
    run, _, frames = made(engine, name)
    data = import_file(str(run / "data.lmp")).compute()
    p, f = data.particles, frames[0]
    order = np.argsort(np.asarray(p.identifiers))
    assert np.array_equal(np.asarray(p.identifiers)[order], f.ids)
    assert np.array_equal(np.asarray(p.particle_types)[order], f.types)
    within_ulps(np.asarray(p.positions)[order], f.x, 4)
    within_ulps(np.asarray(p.velocities)[order], f.v, 4)


# ----------------------------------------------------------------------------------------------------- ASE

@pytest.mark.parametrize("engine,name", RUNS)
def test_ase_reads_the_dump_in_reduced_units(made, engine, name):
    ase_io = pytest.importorskip("ase.io")
    run, _, frames = made(engine, name)
    # units="ASE": no conversion (ASE knows no "lj"); np.loadtxt parses exactly, so positions are exact and
    # the velocities pass through ASE's momenta (m v) / m: 1 ulp each way
    atoms = ase_io.read(run / "traj.dump", format="lammps-dump-text", index=":", units="ASE")
    assert len(atoms) == len(frames)
    for a, f in zip(atoms, frames):
        assert a.info["timestep"] == f.step
        assert np.array_equal(a.arrays["type"], f.types)  # sorted by id, as twoview's frames
        assert np.array_equal(a.positions, f.x)
        within_ulps(a.get_velocities(), f.v, 2)
        assert np.array_equal(a.get_celldisp().ravel(), f.lo)
        assert np.array_equal(a.cell.lengths(), f.hi - f.lo)
        assert tuple(a.pbc) == f.periodic
        for c in extra_columns(f):  # kept because of the d_ prefix
            assert np.array_equal(a.arrays[column_label(c)], f.columns[c])


@pytest.mark.parametrize("engine,name", [pytest.param("reference", "sph-gas"), pytest.param("lammps", "sph-gas")])
def test_ase_default_units_convert_velocities_only(made, engine, name):
    """ASE's default units="metal" reads lengths as Angstrom (its own length: unchanged) and velocities as
    Angstrom/ps, which it turns into Angstrom per ASE time unit: v / (1000 ase.units.fs)."""
    ase_io = pytest.importorskip("ase.io")
    from ase.units import fs

    run, _, frames = made(engine, name)
    a, f = ase_io.read(run / "traj.dump", format="lammps-dump-text", index=-1), frames[-1]
    assert np.array_equal(a.positions, f.x)
    np.testing.assert_allclose(a.get_velocities() * 1000.0 * fs, f.v, rtol=8 * EPS64, atol=0)
    assert np.abs(f.v).max() > 0  # the comparison saw moving particles


@pytest.mark.parametrize("engine,name", [p for p in LAMMPS_RUNS if p.values[1] in ("chain", "free-expansion")])
def test_ase_reads_atomic_and_bond_data_files(made, engine, name):
    ase_io = pytest.importorskip("ase.io")
    run, _, frames = made(engine, name)
    a, f = ase_io.read(run / "data.lmp", format="lammps-data", units="ASE"), frames[0]
    within_ulps(a.positions, f.x, 1)
    within_ulps(a.get_velocities(), f.v, 2)
    assert np.all(a.get_masses() == 1.0)  # the Masses section (unit masses in these scenes)


# ---------------------------------------------------------------------------------------------- MDAnalysis

@pytest.mark.parametrize("engine,name", RUNS)
def test_mdanalysis_reads_the_dump_shifted_to_float32(made, engine, name):
    mda = pytest.importorskip("MDAnalysis")
    run, dt, frames = made(engine, name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "Guessed all Masses to 1.0"
        u = mda.Universe(str(run / "traj.dump"), format="LAMMPSDUMP", dt=dt, additional_columns=True)
    assert len(u.trajectory) == len(frames)
    for ts, f in zip(u.trajectory, frames):
        assert ts.data["step"] == f.step and ts.time == pytest.approx(f.step * dt, rel=1e-12)
        order = np.argsort(u.atoms.ids)
        assert np.array_equal(u.atoms.ids[order], f.ids)
        assert np.array_equal(u.atoms.types[order].astype(int), f.types)
        x, v = ts.positions[order], ts.velocities[order]
        assert x.dtype == np.float32 and v.dtype == np.float32
        # MDAnalysis subtracts the box's lo (its box starts at 0) and rounds to float32: the error is at most
        # half a float32 ulp of the larger of |x| and |x - lo|, allowed EPS32 times that scale
        shifted = f.x - f.lo
        scale = max(np.abs(f.x).max(), np.abs(shifted).max())
        np.testing.assert_allclose(x, shifted, rtol=0, atol=EPS32 * scale)
        np.testing.assert_allclose(v, f.v, rtol=0, atol=EPS32 * max(np.abs(f.v).max(), 1e-300))
        np.testing.assert_allclose(ts.dimensions[:3], f.hi - f.lo, rtol=EPS32, atol=0)
        for c in extra_columns(f):  # further columns stay float64, exact
            assert np.array_equal(ts.data[column_label(c)][order], f.columns[c])


DATA_STYLES = {  # MDAnalysis's atom_style descriptions of twoview's data files (it does not read the hint)
    "atomic": "id type x y z",
    "bond": "id resid type x y z",
    "sph": "id type rho esph cv x y z",
    "smd": "id type resid volume mass kradius cradius x0 y0 z0 x y z",
}


def atom_style(run) -> str:
    """The style in.lmp names, checked against the hint data.lmp carries."""
    deck = next(ln.split()[1] for ln in (run / "in.lmp").read_text().splitlines() if ln.startswith("atom_style "))
    hint = next(ln for ln in (run / "data.lmp").read_text().splitlines() if ln.startswith("Atoms"))
    assert hint == f"Atoms # {deck}"
    return deck


@pytest.mark.parametrize("engine,name", LAMMPS_RUNS)
def test_mdanalysis_reads_data_files_given_their_atom_style(made, engine, name):
    mda = pytest.importorskip("MDAnalysis")
    run, _, frames = made(engine, name)
    f = frames[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "Unknown masses are set to 0.0" (smd keeps its masses per atom)
        kw = {"format": "DATA", "atom_style": DATA_STYLES[atom_style(run)]}
        u = mda.Universe(str(run / "data.lmp"), convert_units=False, **kw)
        converted = mda.Universe(str(run / "data.lmp"), **kw)
    order = np.argsort(u.atoms.ids)
    assert np.array_equal(u.atoms.ids[order], f.ids)
    # data files are not shifted: float32 rounding of x only
    np.testing.assert_allclose(u.atoms.positions[order], f.x, rtol=0, atol=EPS32 * np.abs(f.x).max())
    np.testing.assert_allclose(u.atoms.velocities[order], f.v, rtol=0, atol=EPS32 * max(np.abs(f.v).max(), 1e-300))
    # without convert_units=False the data file's velocities are read as Angstrom/fs and given in Angstrom/ps
    np.testing.assert_allclose(converted.atoms.velocities[order], 1000.0 * u.atoms.velocities[order], rtol=1e-6)
    if name == "chain":
        assert len(u.bonds) == 8  # the periodic ring's bonds


@pytest.mark.parametrize("name", ["chain", "free-expansion", "sph-gas", "spam-column", "penetration"])
def test_bare_lmp_runs_each_kind_of_deck(made, tmp_path, name):
    """A deck of each kind (bond, pair, SPH package, surface-energy MD, MACHDYN solid) written by twoview deck
    runs under bare lmp and dumps what the in-process run dumps."""
    run, _, frames = made("lammps", name)
    out = tmp_path / "deck"
    sets = [a for s in SMALL[name] for a in ("--set", s)]
    r = subprocess.run([sys.executable, "-m", "twoview", "deck", name, *sets, "--steps", "7", "--dump-every", "3",
                        "--thermo-every", "3", "--integrator", "verlet", "-q", "-o", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    subprocess.run([executable("lmp"), "-in", "in.lmp"], cwd=out, check=True, capture_output=True, timeout=120)
    assert (out / "log.lammps").read_text().rstrip().splitlines()[-1].startswith("Total wall time")
    bare = list(iter_frames(out / "traj.dump"))
    assert [f.step for f in bare] == [f.step for f in frames] and list(bare[-1].columns) == list(frames[-1].columns)
    # in-process the surface energy is a fix external callback, in the bare deck meam/spline: the two agree to
    # ~1e-12 (README, spam-column); every other deck is the same commands, so the same numbers
    tol = 1e-10 if name == "spam-column" else 0.0
    for a, b in zip(bare, frames):
        assert np.array_equal(a.ids, b.ids)
        np.testing.assert_allclose(a.x, b.x, rtol=0, atol=tol)
        np.testing.assert_allclose(a.v, b.v, rtol=0, atol=tol)


# ---------------------------------------------------------------------------------------- twoview's reader

def test_dumps_with_the_bare_column_names_read_the_same(tmp_path):
    """Run directories written before the d_ labels (``rho e``) read as before, by twoview and MDAnalysis."""
    rng = np.random.default_rng(5)
    x, v, rho = rng.uniform(0, 4, (6, 2)), rng.normal(size=(6, 2)), rng.uniform(0.5, 2, 6)
    new = tmp_path / "new.dump"
    with new.open("w") as fh:
        write_frame(fh, 0, (0, 0, -1), (4, 4, 1), (True, True, True), np.arange(1, 7), np.ones(6, int), x, v,
                    {"rho": rho, "e": rho / 2})
    text = new.read_text()
    assert "ITEM: ATOMS id type x y z vx vy vz d_rho d_e\n" in text
    old = tmp_path / "old.dump"
    old.write_text(text.replace(" d_rho d_e\n", " rho e\n"))
    a, b = next(iter_frames(new)), next(iter_frames(old))
    assert list(a.columns) == list(b.columns) == ["x", "y", "z", "vx", "vy", "vz", "rho", "e"]
    assert np.array_equal(a.columns["rho"], rho) and np.array_equal(b.columns["e"], rho / 2)
    for path, label in ((new, "d_rho"), (old, "rho")):  # open_universe asks for the file's own label
        u = open_universe(path, dt=0.1, additional_columns=["rho"])
        assert np.array_equal(u.trajectory.ts.data[label], rho)


def test_column_labels():
    assert column_label("rho") == "d_rho" and column_name("d_rho") == "rho" and column_name("rho") == "rho"
    assert column_name("id") == "id" and column_name(column_label("sxx")) == "sxx"
    with pytest.raises(ReadError, match="does not exist"):
        open_universe("/nonexistent/traj.dump", dt=1.0, additional_columns=["rho"])
