"""The box a dump states holds its atoms: open axes shrink-wrapped per frame as LAMMPS's ``boundary s`` writes them.

Every scene runs small and briefly on both engines.  The reference engine writes the atoms' extent widened by
1e-4 of the box length (LAMMPS's SMALL, src/domain.cpp), so every atom of every frame lies in the stated box and
the first frame's box equals the one LAMMPS states for the same positions.  LAMMPS resets a shrink-wrapped box
(and remaps periodic atoms) only when it rebuilds its neighbour lists, which it does as soon as an atom has moved
more than half the skin (``neigh_modify ... check yes``, see the neigh_modify docs): its atoms lie at most
skin/2 outside the box it states.
"""

import subprocess

import numpy as np
import pytest

from twoview.engines.lammps.loader import executable
from twoview.scenes import load_scene
from twoview.trajio import SHRINK_MARGIN, iter_frames, shrink_wrapped, write_frame
from twoview.workflows.run import run_scene

from test_readers import SMALL

# 40 steps: long enough for the shock tube's gas to pass its fixed box (16 of 112 atoms, up to 0.96 beyond it)
RUN = {"steps": 40, "dump_every": 10, "thermo_every": 10, "integrator": "verlet"}
RUNS = [pytest.param(name, id=name) for name in SMALL]


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    root, cache = tmp_path_factory.mktemp("dump-box"), {}

    def get(engine, name):
        if (engine, name) not in cache:
            scene = load_scene(name, SMALL[name], RUN)
            out = root / f"{engine}-{name}"
            assert run_scene(scene, out, engine, progress=False)["status"] == "ok"
            cache[engine, name] = out, scene, list(iter_frames(out / "traj.dump"))
        return cache[engine, name]

    return get


def box_lines(run) -> list[list[str]]:
    return [ln.split()[3:6] for ln in (run / "traj.dump").open() if ln.startswith("ITEM: BOX BOUNDS")]


def header_flags(run) -> list[str]:
    return box_lines(run)[0]


def beyond_box(frame) -> float:
    """How far the farthest atom lies outside the frame's stated box (0 when all are inside)."""
    x = frame.x
    return float(np.max(np.maximum(np.maximum(frame.lo - x, 0.0), np.maximum(x - frame.hi, 0.0)), initial=0.0))


@pytest.mark.parametrize("name", RUNS)
def test_reference_dump_box_holds_every_atom(made, name):
    run, scene, frames = made("reference", name)
    lo0, hi0, per = scene.box.embedded()
    assert header_flags(run) == ["pp" if p else "ss" for p in per]  # the first frame: the scene's axes
    assert all(flag in ("pp", "ss") for line in box_lines(run) for flag in line)  # a lateral release opens x
    for f in frames:
        assert beyond_box(f) == 0.0, f"step {f.step}"
        for k in range(3):
            if f.periodic[k]:  # periodic axes keep the scene's box
                assert (f.lo[k], f.hi[k]) == (lo0[k], hi0[k])
            else:  # open axes: the atoms' extent and LAMMPS's margin, 1e-4 of the box length (exact arithmetic)
                margin = SHRINK_MARGIN * (hi0[k] - lo0[k])
                assert f.lo[k] == f.x[:, k].min() - margin and f.hi[k] == f.x[:, k].max() + margin


@pytest.mark.parametrize("name", RUNS)
def test_lammps_dump_box_and_flags_agree_with_the_reference(made, name):
    ref_run, scene, ref = made("reference", name)
    run, _, frames = made("lammps", name)
    assert header_flags(run) == header_flags(ref_run)  # the deck's boundary p/s, the reference's pp/ss
    skin = next(float(ln.split()[1]) for ln in (run / "in.lmp").read_text().splitlines()
                if ln.startswith("neighbor "))
    for f in frames:
        assert beyond_box(f) <= skin / 2, f"step {f.step}"
    # step 0: both engines state the box of the same initial positions (LAMMPS shrink-wraps at setup), so a
    # reader's x - lo (MDAnalysis) agrees between them to roundoff on the scene's axes (the z extent of a 2D
    # deck is the deck's own: the solid decks keep z in [-0.5, 0.5])
    d = scene.dimension
    tol = 1e-12 * float(np.max(scene.box.lengths))
    assert np.allclose(frames[0].lo[:d], ref[0].lo[:d], rtol=0, atol=tol)
    assert np.allclose(frames[0].hi[:d], ref[0].hi[:d], rtol=0, atol=tol)


def test_shrink_wrapped_by_hand():
    x = np.array([[1.0, 2.0, 0.0], [3.0, -5.0, 0.0], [np.inf, 0.0, 0.0]])
    lo, hi = shrink_wrapped([0, -10, -1], [10, 10, 1], (False, False, True), x)
    # x: extent [1, 3] of the finite values, margin 1e-4 x 10; y: [-5, 2], margin 1e-4 x 20; z periodic: as given
    assert lo.tolist() == [1.0 - 1e-3, -5.0 - 2e-3, -1.0] and hi.tolist() == [3.0 + 1e-3, 2.0 + 2e-3, 1.0]
    lo, hi = shrink_wrapped([0, 0, 0], [1, 1, 1], (False, True, True), np.zeros((0, 3)))
    assert lo.tolist() == [0, 0, 0] and hi.tolist() == [1, 1, 1]  # no atom: the scene's box


def test_write_frame_states_ss_on_open_axes(tmp_path):
    with open(tmp_path / "d.dump", "w") as fh:
        write_frame(fh, 0, (0, 0, -1), (4, 4, 1), (False, True, True), [1, 2], [1, 1], [[-2.0, 1.0], [9.0, 3.0]],
                    np.zeros((2, 2)), shrink_open=True)
    text = (tmp_path / "d.dump").read_text()
    assert "ITEM: BOX BOUNDS ss pp pp\n" in text
    (f,) = iter_frames(tmp_path / "d.dump")
    assert f.periodic == (False, True, True) and f.lo[0] == -2.0 - 4e-4 and f.hi[0] == 9.0 + 4e-4


def test_ovito_export_of_a_reference_dump_reads_in_lammps(made, tmp_path):
    """OVITO's data file of the shock tube's last frame, whose gas has left the scene's fixed box, is read by bare
    lmp with every atom assigned (a box that did not hold them gave "Did not assign all atoms correctly")."""
    ovito_io = pytest.importorskip("ovito.io")
    run, scene, frames = made("reference", "shock-tube")
    lo0, hi0, _ = scene.box.embedded()
    last = frames[-1]
    assert (last.x[:, 0] < lo0[0]).any() or (last.x[:, 0] > hi0[0]).any()  # the case this test is about
    pipeline = ovito_io.import_file(str(run / "traj.dump"))
    ovito_io.export_file(pipeline, str(tmp_path / "data.lmp"), "lammps/data", atom_style="atomic",
                         frame=pipeline.source.num_frames - 1)
    # f on the open axis: read_data keeps only atoms inside the box (no shrink-wrap to rescue them); 3D, since
    # OVITO writes a general triclinic cell (avec, bvec, cvec), which LAMMPS takes in 2D only with cvec = (0, 0, 1)
    (tmp_path / "in.lmp").write_text("units lj\ndimension 3\nboundary f p p\natom_style atomic\n"
                                     "read_data data.lmp\n")
    out = subprocess.run([executable("lmp"), "-in", "in.lmp", "-log", "none"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-500:]
    assert "Did not assign all atoms correctly" not in out.stdout
    assert f"{last.ids.size} atoms" in out.stdout


def test_lammps_rk4_driver_dumps_shrink_wrapped_open_axes(tmp_path):
    """The RK4 driver writes its own frames from the positions it integrates: the md-column's open y axis is
    stated as the atoms' extent and LAMMPS's margin, every atom inside."""
    scene = load_scene("md-column", SMALL["md-column"], {**RUN, "integrator": "rk4"})
    assert run_scene(scene, tmp_path / "o", "lammps", progress=False, fixed={"integrator"})["status"] == "ok"
    assert header_flags(tmp_path / "o") == ["pp", "ss", "pp"]
    margin = SHRINK_MARGIN * scene.box.lengths[1]
    for f in iter_frames(tmp_path / "o" / "traj.dump"):
        assert beyond_box(f) == 0.0
        assert f.lo[1] == f.x[:, 1].min() - margin and f.hi[1] == f.x[:, 1].max() + margin


OPEN = [pytest.param(n, id=n) for n in ("md-column", "penetration", "shock-tube", "solid-block", "spam-column")]


@pytest.mark.parametrize("name", OPEN)
def test_mdanalysis_reads_the_same_positions_from_both_engines(made, name):
    """MDAnalysis shifts positions by the box's lo: with the same stated box at step 0 (same initial positions)
    the two engines' first frames read alike, to float32 rounding (2^-24 of |x - lo| each, twice)."""
    from twoview.trajio import open_universe

    ref_run, scene, _ = made("reference", name)
    lmp_run, _, _ = made("lammps", name)
    d = scene.dimension
    got = [open_universe(r / "traj.dump", scene.run.dt).trajectory[0].positions[:, :d].astype(float)
           for r in (ref_run, lmp_run)]
    ids = [open_universe(r / "traj.dump", scene.run.dt).atoms.ids for r in (ref_run, lmp_run)]
    a, b = (g[np.argsort(i)] for g, i in zip(got, ids))
    assert np.max(np.abs(a - b)) <= 2 * 2.0 ** -24 * float(np.max(scene.box.lengths)) * 2
