"""The Python API as a notebook uses it: one long-lived process that imports, runs, plots and displays in any
order.  Nothing twoview does may change that process's state behind its back (matplotlib's backend, pyplot's
figures, signal handlers), names must keep meaning the same thing, values must display briefly, and a policy
that changes what was asked for must say so where the user looks (Python's warnings, the CLI's stderr)."""

import ast
import json
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import twoview as tv
from twoview import cli
from twoview.errors import InputError, PolicyWarning, RunWarning
from twoview.scene.loader import scene_to_toml
from twoview.trajio import iter_frames

SRC = Path(tv.__file__).parent

# the built-in scenes as the README's table lists them (eleven, one module each under twoview/scenes/)
BUILTIN = ["chain", "collision", "free-expansion", "heat-conduction", "md-column", "penetration", "shock-tube",
           "solid-block", "spam-column", "spam-free-expansion", "sph-gas"]


def _python(code: str, cwd: Path, timeout: int = 240) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter (a notebook kernel's state: nothing imported, Python's default warning
    filters)."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


# --- figures: no backend switching, no pyplot state ------------------------------------------------------------

def test_compare_with_out_leaves_the_backend_and_pyplot_alone(tmp_path):
    # A notebook's backend (here svg, a stand-in for the inline backend) and its open pyplot figure must survive
    # tv.compare(..., out=...), which draws comparison.png; before, plotting called matplotlib.use("Agg").
    p = _python("""
        import matplotlib
        matplotlib.use("svg")
        import matplotlib.pyplot as plt
        plt.plot([0, 1], [1, 0])
        import twoview as tv
        s = tv.scene("chain", steps=20, dump_every=10, thermo_every=5)
        a, b = tv.run(s, "reference", "a"), tv.run(s, "reference", "b")
        tv.compare(a, b, out="cmp")
        print(matplotlib.get_backend(), plt.get_fignums())
    """, tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split("\n")[-2] == "svg [1]"
    assert (tmp_path / "cmp" / "comparison.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figures_need_no_pyplot_at_all(tmp_path):
    # Drawing a figure imports no pyplot (so it cannot pick or switch a backend), and the PNG is the one pyplot
    # with Agg draws (the same pixels byte for byte: the same Agg canvas renders both).
    p = _python("""
        import sys
        import numpy as np
        from twoview import plotting
        t = np.linspace(0.0, 1.0, 11)
        series = {"frame_time": t, "position_difference": t ** 2, "velocity_difference": t, "thermo_time": t,
                  "energy_difference": t}
        plotting.comparison_figure("bare.png", series, ("a", "b"))
        print("matplotlib.pyplot" in sys.modules)
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        class Pyplot:
            figure, subplots, close = staticmethod(plt.figure), staticmethod(plt.subplots), staticmethod(plt.close)
        plotting._plt = lambda: Pyplot
        plotting.comparison_figure("pyplot.png", series, ("a", "b"))
    """, tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "False"
    assert (tmp_path / "bare.png").read_bytes() == (tmp_path / "pyplot.png").read_bytes()


def test_figure_code_uses_only_what_bare_figures_provide():
    # Every plt.<name> of the figure modules must be one plotting.Figures provides (anything else would need
    # pyplot, with its backend and state), and no module imports pyplot or chooses a backend.
    from twoview.plotting import Figures

    provided = {n for n in vars(Figures) if not n.startswith("_")}
    used, offenders = set(), []
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "plt":
                used.add(node.attr)
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + ([node.module] if isinstance(node, ast.ImportFrom) else [])
                if any(n and "pyplot" in n for n in names) or (
                        isinstance(node, ast.ImportFrom) and node.module == "matplotlib" and
                        any(a.name == "pyplot" for a in node.names)):
                    offenders.append(f"{path.name}: imports pyplot")
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use" \
                    and isinstance(node.func.value, ast.Name) and node.func.value.id == "matplotlib":
                offenders.append(f"{path.name}: matplotlib.use")
    assert used and used <= provided, sorted(used - provided)
    assert not offenders


# --- tv.scenes and the other names ----------------------------------------------------------------------------

ORDERS = {"sorted": "names.sort()", "reversed": "names.sort(reverse=True)",
          "shuffled": "random.Random(7).shuffle(names)",
          "scenes first": "names.sort(key=lambda n: (not n.startswith('twoview.scenes'), n))"}


@pytest.mark.parametrize("order", ORDERS)
def test_scenes_and_scene_are_callable_however_the_subpackages_were_imported(tmp_path, order):
    # `import twoview as tv; tv.scenes()` raised "'module' object is not callable" once twoview.scenes (the
    # subpackage) had been imported by anything.  Call before, import every module in some order, call again.
    p = _python(f"""
        import importlib, json, pkgutil, random
        import twoview as tv
        first = tv.scenes()
        names = [m.name for m in pkgutil.walk_packages(tv.__path__, "twoview.") if m.name != "twoview.__main__"]
        {ORDERS[order]}
        for n in names:
            importlib.import_module(n)
        import twoview.scenes, twoview.scene
        from twoview import scenes
        print(json.dumps({{"first": first, "then": tv.scenes(), "again": scenes(), "n": len(names),
                          "chain": tv.scene("chain", n=12).particles.n,
                          "callable": sorted(k for k in tv.__all__ if callable(getattr(tv, k)))}}))
    """, tmp_path)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["first"] == r["then"] == r["again"] == BUILTIN
    assert r["n"] > 100 and r["chain"] == 12
    # every API function and class, and every error and warning kind, stays callable
    assert set(r["callable"]) == set(tv.__all__) - {"errors"}


def test_no_api_name_is_a_module_that_could_shadow_it():
    # The class of the scenes bug: an API name that is also a submodule of twoview.  Only scene and scenes are,
    # and those two subpackages are callable as their functions; any other would shadow its function.
    import pkgutil

    modules = {m.name.split(".")[1] for m in pkgutil.walk_packages(tv.__path__, "twoview.")}
    assert modules & set(tv.__all__) == {"scene", "scenes", "errors"}
    import twoview.scene as scene_package
    import twoview.scenes as scenes_package

    assert scenes_package() == BUILTIN and scene_package("chain", n=9).particles.n == 9
    assert tv.scenes() == BUILTIN


def test_dir_lists_the_api_and_star_import_gives_it():
    listed = dir(tv)
    for name in ("run", "open_run", "compare", "scene", "scenes", "show", "validate", "Run", "InputError",
                 "ReadError", "EngineError", "EngineUnavailable", "PolicyWarning", "errors"):
        assert name in listed and name in tv.__all__
    assert not [n for n in listed if n.startswith("_") and not n.startswith("__")]
    space: dict = {}
    exec("from twoview import *", space)
    assert space["run"] is tv.api.run and space["InputError"] is InputError


# --- signal handlers ------------------------------------------------------------------------------------------

def test_cli_main_restores_the_sigterm_handler(monkeypatch, capsys):
    # cli.main installs its SIGTERM handler only while a command runs; calling it from Python (twice, after a
    # success, a bad input and an interrupted command) leaves the caller's handler in place.
    def mine(signum, frame):
        pass

    seen = []

    def interrupted(args):
        seen.append(signal.getsignal(signal.SIGTERM))
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, mine)
    try:
        for argv, code in ((["scenes"], 0), (["scenes"], 0), (["show", "no-such-scene"], 2)):
            assert cli.main(argv) == code
            assert signal.getsignal(signal.SIGTERM) is mine
        monkeypatch.setitem(cli.COMMANDS, "scenes", interrupted)
        assert cli.main(["scenes"]) == 130
        assert seen == [cli._on_sigterm]  # handled as Ctrl-C while the command ran
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, old)
    capsys.readouterr()


def test_the_api_installs_no_signal_handler(tmp_path):
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    tv.run(tv.scene("chain", steps=10, dump_every=10), "reference", tmp_path / "r")
    assert {s: signal.getsignal(s) for s in before} == before


# --- Run.universe ---------------------------------------------------------------------------------------------

def test_universe_has_the_scenes_masses_and_further_columns(tmp_path):
    # The shock tube's two types have masses 1 and 0.25 (the scene's own particles, by id); MDAnalysis alone
    # guesses 1.0 for a numeric type.
    scene = tv.scene("shock-tube", x_min=-20, x_max=30, steps=4, dump_every=2)
    run = tv.run(scene, "reference", tmp_path / "st")
    u = run.universe()
    assert set(np.unique(u.atoms.masses)) == {0.25, 1.0}
    assert np.array_equal(u.atoms.masses, scene.particles.masses)
    # further columns: True (all), a name, a list; the values are the dump's, read by twoview's own reader
    frames = list(iter_frames(run.path / "traj.dump"))
    for cols, want in ((True, {"d_rho", "d_e"}), ("rho", {"d_rho"}), (["rho", "e"], {"d_rho", "d_e"})):
        u = run.universe(additional_columns=cols)
        assert want <= set(u.trajectory[0].data)
        for ts, fr in zip(u.trajectory, frames):
            assert np.array_equal(ts.data["d_rho"], fr.columns["rho"]) if "d_rho" in want else True
    with pytest.raises(InputError, match="additional_columns"):
        run.universe(additional_columns=5)


def test_universe_refuses_masses_that_do_not_cover_the_types(tmp_path):
    from twoview.errors import ReadError
    from twoview.trajio import open_universe

    run = tv.run(tv.scene("shock-tube", x_min=-20, x_max=30, steps=2, dump_every=2), "reference", tmp_path / "st")
    for bad in ({"1": 1.0}, {"1": 1.0, "2": -0.25}, {"1": 1.0, "2": "0.25"}, [1.0, 0.25]):
        with pytest.raises(ReadError, match="mass"):
            open_universe(run.path / "traj.dump", 0.05, masses_by_type=bad)


# --- short reprs ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", BUILTIN)
def test_scene_repr_is_short_and_show_has_everything(name):
    s = tv.scene(name)
    r = repr(s)
    assert len(r) < 400  # the dataclass repr printed 18-20 thousand characters (every particle's arrays)
    assert r.startswith(f"Scene({name!r}: {s.particles.n} particles, {s.dimension}D")
    assert f"dt = {s.run.dt:g}, {s.run.steps} steps" in r and s.run.integrator in r
    assert tv.show(s) == scene_to_toml(s)


def test_frame_repr_is_short(tmp_path):
    run = tv.run(tv.scene("chain", n=64, steps=10, dump_every=10), "reference", tmp_path / "c")
    fr = run.last_frame()
    r = repr(fr)
    assert len(r) < 300 and r.startswith("Frame(step 10: 64 particles, box [0, 64]")
    assert fr.x.shape == (64, 3)  # the arrays stay where they were


# --- a policy that changes what was asked for -----------------------------------------------------------------

def test_rk4_scene_on_lammps_warns_in_python(tmp_path):
    scene = tv.scene("chain", steps=20, dump_every=10)  # the chain's integrator is rk4
    assert scene.run.integrator == "rk4"
    with pytest.warns(PolicyWarning, match="velocity Verlet") as got:
        run = tv.run(scene, "lammps", tmp_path / "l")
    assert run.summary["integrator"] == "verlet" and run.summary["notes"] == [str(got[0].message)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", PolicyWarning)  # asked for on purpose: no policy applies, no warning
        fixed = tv.run(scene, "lammps", tmp_path / "f", integrator_fixed=True)
    assert fixed.summary["integrator"] == "rk4" and "notes" not in fixed.summary


def test_policy_warning_is_shown_every_time_with_default_filters(tmp_path):
    # Python shows a repeated warning once by default; a notebook that runs two rk4 scenes on LAMMPS must be
    # told twice.
    p = _python("""
        import twoview as tv
        from twoview.workflows.run import prepare
        s = tv.scene("chain", steps=10, dump_every=10)
        for _ in range(2):  # one place in the code: Python's default shows the second time nothing
            prepare(s, "lammps")
        tv.run(s, "lammps", "a")
    """, tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stderr.count("PolicyWarning: the scene's integrator is rk4") == 3


@pytest.mark.parametrize("command", ["run", "deck"])
def test_cli_prints_the_policy_note_once(tmp_path, capsys, command):
    argv = [command, "chain", "--steps", "10", "-o", str(tmp_path / "o")]
    assert cli.main(argv + (["--engine", "lammps", "--quiet"] if command == "run" else [])) == 0
    err = capsys.readouterr().err
    assert err.count("twoview: note: the scene's integrator is rk4") == 1
    assert "PolicyWarning" not in err


def test_run_warning_for_a_drifting_energy(tmp_path):
    # Verlet on the chain with dt = 0.5 (omega_max dt = 1, stable below 2) keeps a bounded but large energy
    # error: summary.json's warnings hold the drift, and tv.run says so as a RunWarning, as the CLI prints it.
    scene = tv.scene("chain", integrator="verlet", dt=0.5, steps=200, dump_every=100)
    with pytest.warns(RunWarning) as got:
        run = tv.run(scene, "reference", tmp_path / "w")
    assert run.ok and [str(w.message) for w in got if w.category is RunWarning] == run.summary["warnings"]


# --- a real notebook ------------------------------------------------------------------------------------------

NOTEBOOK_CELLS = [
    "import signal\nimport twoview as tv\nfrom twoview import cli\ntv.scenes() == tv.scenes()",
    "%matplotlib inline\nimport matplotlib.pyplot as plt\nplt.plot([0, 1], [1, 0]);",
    's = tv.scene("chain", steps=20, dump_every=10, thermo_every=5)\ns',
    'ref = tv.run(s, "reference", "ref")\nlmp = tv.run(s, "lammps", "lmp")\nlmp.summary["integrator"]',
    'tv.compare(lmp, ref, out="cmp")["n_frames_compared"]',
    "plt.plot([0, 1], [0, 1]);",
    "before = signal.getsignal(signal.SIGTERM)\n"
    'cli.main(["scenes"]), cli.main(["scenes"]), signal.getsignal(signal.SIGTERM) == before',
    "lmp.last_frame()",
    "tv.scenes()",
]


def _cell_text(cell) -> str:
    """What a cell showed: its value's text/plain, and the text it printed (stdout, stderr)."""
    out = []
    for o in cell.outputs:
        if o.output_type == "execute_result":
            out.append(o.data.get("text/plain", ""))
        elif o.output_type == "stream":
            out.append(o.text)
        elif o.output_type == "error":
            out.append(f"{o.ename}: {o.evalue}")
    return "".join(out)


def test_the_api_in_a_real_notebook(tmp_path):
    # A Jupyter kernel driven by nbclient, as a user's notebook runs: inline figures before and after a
    # comparison that draws its PNG, tv.scenes() called again after every import, the CLI called inside the
    # kernel, short values, the policy's warning visible in the cell's output.
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in NOTEBOOK_CELLS])
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    cells = nb.cells
    text = [_cell_text(c) for c in cells]
    assert text[0] == "True"
    # one inline PNG from each plotting cell, before the comparison and after it
    assert [sum("image/png" in o.get("data", {}) for o in cells[k].outputs) for k in (1, 5)] == [1, 1]
    assert text[2].startswith("Scene('chain': 8 particles, 1D") and len(text[2]) < 400
    assert "PolicyWarning: the scene's integrator is rk4" in text[3] and text[3].endswith("'verlet'")
    assert text[4] == "3" and (tmp_path / "cmp" / "comparison.png").is_file()
    assert text[6].endswith("(0, 0, True)")
    assert text[7].startswith("Frame(step 20: 8 particles") and len(text[7]) < 300
    assert ast.literal_eval(text[8]) == BUILTIN


def test_a_time_that_is_no_whole_number_of_steps_warns():
    # time = 1 at dt = 0.3 runs round(1 / 0.3) = 3 steps, t = 0.9: what was asked for changes, so it says so
    with pytest.warns(PolicyWarning, match=r"the run is 3 steps, t = 0.9") as got:
        s = tv.scene("chain", time=1.0, dt=0.3)
    assert s.run.steps == 3 and len(got) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", PolicyWarning)  # whole numbers of steps (3 x 0.1 is 0.30000000000000004)
        assert tv.scene("chain", time=0.3, dt=0.1).run.steps == 3
        for name in BUILTIN:  # the built-in scenes' own durations are no request
            tv.scene(name)


def test_cli_prints_the_time_note(capsys):
    assert cli.main(["show", "chain", "--time", "1", "--dt", "0.3"]) == 0
    out = capsys.readouterr()
    assert "steps = 3" in out.out
    assert out.err.count("twoview: note: time = 1 is not a whole number of steps of dt = 0.3") == 1
