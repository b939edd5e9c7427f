"""Classes of bad input, each closed as a class: one typing rule for every number from a file, bounds on derived
quantities (not only on inputs), memory estimated from every size parameter against the limit the process really
has, and typed errors from every argument of the Python API."""

import math
import resource
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import twoview.api as tv
from twoview.cli import main
from twoview.errors import InputError, ReadError
from twoview.resources import (BYTES_PER_PARTICLE, cgroup_headroom, check_memory, estimated_bytes, memory_limit,
                               rlimit_headroom)
from twoview.scene.builder import Built, SceneBuilder
from twoview.scene.loader import COMMON, LAMMPS_OPTIONS, MAX_STEPS, builtin_scenes, resolve
from twoview.scene.model import Box, Particles
from twoview.scene.params import Param, typed_value
from twoview.scenes import get_builder, load_scene, read_scene_file

CHAIN = (Path(__file__).resolve().parents[1] / "inputs" / "chain.toml").read_text()


def one_line_refusal(argv, capsys) -> str:
    rc = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("twoview: error: "), (rc, err)
    return lines[0]


# ---- 1. one typing rule for every number from a file ------------------------------------------------------------

# (the line of inputs/chain.toml replaced, its replacement, the key the refusal must name)
TYPED_WRONG = {
    "n-string": ("n = 8 ", 'n = "8" ', "n"),
    "n-float": ("n = 8 ", "n = 8.5 ", "n"),
    "n-bool": ("n = 8 ", "n = true ", "n"),
    "n-float-integral": ("n = 8 ", "n = 8.0 ", "n"),
    "amplitude-string": ("amplitude = 0.5", 'amplitude = "0.5"', "amplitude"),
    "amplitude-bool": ("amplitude = 0.5", "amplitude = true", "amplitude"),
    "amplitude-huge-int": ("amplitude = 0.5", "amplitude = " + "9" * 400, "amplitude"),
    "dt-string": ("dt = 0.01", 'dt = "0.01"', "dt"),
    "dt-bool": ("dt = 0.01", "dt = false", "dt"),
    "time-string": ("time = 102.4", 'time = "102.4"', "time"),
    "integrator-number": ('integrator = "rk4"', "integrator = 4", "integrator"),
    "thermo-float": ("thermo_every = 1", "thermo_every = 1.0", "thermo_every"),
    "dump-string": ("dump_every = 10", 'dump_every = "10"', "dump_every"),
    "mode-number": ('mode = "1"', "mode = 1", "mode"),
    "lammps-points-string": ("[run]", '[lammps]\ntable_points = "100"\n[run]', "table_points"),
    "lammps-sort-int": ("[run]", "[lammps]\natom_sort = 1\n[run]", "atom_sort"),
    "lammps-inner-string": ("[run]", '[lammps]\ntable_inner = "1e-6"\n[run]', "table_inner"),
    "lammps-threads-float": ("[run]", "[lammps]\nthreads = 2.0\n[run]", "threads"),
    "title-number": ('title = "', 'title = 5\n# "', "title"),
    "time-and-steps": ("time = 102.4", "time = 102.4\nsteps = 100", "time and steps"),
}


def scene_file(tmp_path, old: str, new: str) -> Path:
    assert old in CHAIN
    f = tmp_path / "my.toml"
    f.write_text(CHAIN.replace(old, new, 1))
    return f


def test_the_unchanged_scene_file_is_accepted(tmp_path, capsys):
    # the control of the cases below: each differs from this file in one value only
    assert main(["show", str(scene_file(tmp_path, "n = 8 ", "n = 8 "))]) == 0


@pytest.mark.parametrize("case", TYPED_WRONG)
def test_file_values_follow_one_typing_rule(case, tmp_path, capsys):
    old, new, key = TYPED_WRONG[case]
    line = one_line_refusal(["show", str(scene_file(tmp_path, old, new))], capsys)
    assert key in line and "my.toml" in line, line


@pytest.mark.parametrize("case", ["lammps-points-string", "dt-string"])
def test_the_same_values_typed_are_accepted(case, tmp_path):
    old, new, _ = TYPED_WRONG[case]
    scene = load_scene(str(scene_file(tmp_path, old, new.replace('"', ""))))
    assert scene.run.dt == 0.01 and scene.lammps.table_points in (100, 20000)


def test_a_float_key_takes_an_integer_as_a_float(tmp_path):
    scene = load_scene(str(scene_file(tmp_path, "spring = 1.0", "spring = 2")))
    assert type(scene.parameters["spring"]) is float and scene.parameters["spring"] == 2.0


def test_steps_alone_in_the_run_table_are_used(tmp_path):
    scene = load_scene(str(scene_file(tmp_path, "time = 102.4", "steps = 100")))
    assert scene.run.steps == 100


def test_set_text_is_parsed_as_before():
    s = load_scene("chain", ["n=12", "dt=0.02", "amplitude=1e-1", "lammps.atom_sort=true",
                             "lammps.table_points=1_000", "steps=7"])
    assert (s.particles.n, s.run.dt, s.parameters["amplitude"], s.lammps.atom_sort, s.lammps.table_points,
            s.run.steps) == (12, 0.02, 0.1, True, 1000, 7)


@pytest.mark.parametrize("text", ["n=\u0661\u0662", "n=\uff18", "dt=\u0660.1", "n=8.0", "n=1e3", "n=true"])
def test_set_text_other_than_ascii_numbers_is_refused(text):
    # int() and float() read Arabic-Indic and full-width digits; the rule takes ASCII only
    with pytest.raises(InputError, match=text.split("=")[0] + " must be"):
        load_scene("chain", [text])


@pytest.mark.parametrize("value, kind, expected", [
    (8, int, 8), (np.int64(8), int, 8), (8, float, 8.0), (np.float32(0.5), float, 0.5), (True, bool, True),
    (np.bool_(False), bool, False), ("x", str, "x"),
])
def test_typed_value_accepts(value, kind, expected):
    out = typed_value("k", value, kind)
    assert out == expected and type(out) is kind


@pytest.mark.parametrize("value, kind", [
    (True, int), (np.bool_(True), int), (8.0, int), (8.5, int), ("8", int), (None, int),
    (True, float), ("0.01", float), (math.nan, float), (math.inf, float), (10**400, float), ([1.0], float),
    (1, bool), ("true", bool), (0, bool), (5, str), (None, str),
])
def test_typed_value_refuses(value, kind):
    with pytest.raises(InputError, match="^k must be"):
        typed_value("k", value, kind)


def test_typed_value_raises_the_readers_error_class():
    with pytest.raises(ReadError, match="dt must be a number"):
        typed_value("dt", "0.1", float, error=ReadError)


# ---- 2. bounds on derived quantities ----------------------------------------------------------------------------

FLOATS = ("1e300", "1e-300", "-1", "0")
INTS = ("1000000000000000000", "-1", "0", "1")


def extreme_cases():
    for name in builtin_scenes():
        builder = get_builder(read_scene_file(name)[1]["scene"])
        keys = [(k, p.type) for k, p in builder.parameters.items()]
        keys += [(k, p.type) for k, (_, p) in COMMON.items()]
        keys += [(f"lammps.{k}", p.type) for k, p in LAMMPS_OPTIONS.items()]
        for key, kind in keys:
            if kind in (int, float):
                for v in (INTS if kind is int else FLOATS):
                    yield name, f"{key}={v}"


def test_extreme_values_on_every_numeric_key_of_every_scene():
    # before: 15 of 784 cases raised (ZeroDivisionError, MemoryError, ValueError, OverflowError); now every case
    # is accepted with finite derived quantities or refused with one line
    cases = list(extreme_cases())
    assert len(cases) > 700
    outcome = {"accepted": 0, "refused": 0}
    for name, text in cases:
        try:
            scene = load_scene(name, [text])
        except InputError as err:
            assert len(str(err).splitlines()) == 1, (name, text, str(err))
            outcome["refused"] += 1
            continue
        outcome["accepted"] += 1
        p = scene.particles
        assert p.n >= 1 and np.all(np.isfinite(p.positions)) and np.all(np.isfinite(p.velocities)), (name, text)
        assert np.all(p.masses > 0) and np.all(np.isfinite(p.masses)), (name, text)
        assert np.all(np.isfinite(scene.box.lengths)) and np.all(scene.box.lengths > 0), (name, text)
        assert 1 <= scene.run.steps <= MAX_STEPS and math.isfinite(scene.run.time) and scene.run.dt > 0, (name, text)
    assert outcome["refused"] > 400 and outcome["accepted"] > 150, outcome


@pytest.mark.parametrize("sets, named", [
    (["n=1024", "rho0=1e300"], "rho0"),  # the reproducer: ZeroDivisionError in default_time before
    (["n=1024", "energy_per_particle=1e-300"], "energy_per_particle"),
])
def test_free_expansion_extremes_are_one_line(sets, named, capsys):
    argv = ["show", "free-expansion"] + [a for s in sets for a in ("--set", s)]
    assert named in one_line_refusal(argv, capsys)


def test_free_expansion_sound_speed_needs_a_positive_temperature():
    # c^2 = rho + 2T, T = E/N - rho/2 (module docstring): E/N = 2 at rho0 = 16 gives T = 2 - 2 = 0
    from twoview.scenes.free_expansion import sound_speed

    assert sound_speed({"rho0": 4.0, "energy_per_particle": 2.0}) == 2.0  # the paper's c = 2
    with pytest.raises(InputError, match="energy_per_particle"):
        sound_speed({"rho0": 16.0, "energy_per_particle": 2.0})


class Fragile(SceneBuilder):
    """A builder whose derived quantities fail for x > 1: a position, then the duration, then a division."""

    name = "fragile"
    parameters = {"x": Param(float, "a number", gt=0), "y": Param(float, "another", gt=0)}

    def build(self, params):
        pos = np.array([[0.5, 0.5]]) * (math.nan if params["x"] > 1 else 1.0)
        return Built(box=Box((0.0, 0.0), (1.0, 1.0), (True, True)), particles=Particles.create(pos, [[0, 0]], 1.0))

    def default_time(self, params):
        return 1.0 / (params["y"] - 2.0)  # y = 2: ZeroDivisionError; y > 2 fine; y < 2 negative


def fragile(sets):
    data = {"scene": "fragile", "parameters": {"x": 1.0, "y": 3.0}, "run": {"integrator": "verlet", "dt": 0.01}}
    return resolve(Fragile(), "fragile", data, Path("fragile.toml"), sets)


def test_the_generic_guard_names_the_keys_given():
    assert fragile([]).particles.n == 1
    with pytest.raises(InputError, match=r"position is not finite, from x = 2\.0$"):
        fragile(["x=2"])
    with pytest.raises(InputError, match=r"duration cannot be computed from y = 2\.0: float division by zero"):
        fragile(["y=2"])
    with pytest.raises(InputError, match=r"duration = -1\.0 from y = 1\.0 is not a finite positive number"):
        fragile(["y=1"])


def test_derived_parameters_must_be_finite():
    # c_p = sqrt((K + 4G/3) / rho): E = 1e300 over rho = 1e-300 overflows, each input within its own bounds
    with pytest.raises(InputError, match=r"derived p_wave_speed is inf, not finite, from youngs = 1e\+300, "
                                         r"density = 1e-300$"):
        load_scene("solid-block", ["youngs=1e300", "density=1e-300"])
    assert load_scene("solid-block", ["youngs=1e100", "density=1e-100"]).parameters["youngs"] == 1e100


def test_spam_column_narrower_than_two_kernel_ranges_is_refused():
    # W mass_above(W) = M: at g = 1e5 the column of mass 640 is compressed to W = 1.69 < 2 h = 6 (h = 3 sqrt(m))
    with pytest.raises(InputError, match=r"g = 100000 makes a column W = 1\.689 wide, not wider than 2 h = 6 "):
        load_scene("spam-column", ["g=1e5"])


def test_a_timestep_longer_than_the_duration_is_refused():
    # n = 1024: side 2 x 32 x 0.5 = 32, c = 2, duration 2 L / c = 32; dt = 1e300 used to run one step of 1e300
    with pytest.raises(InputError, match="shorter than one step"):
        load_scene("free-expansion", ["n=1024", "dt=1e300"])


@pytest.mark.parametrize("text, match", [("lammps.table_inner=4", "table_inner = 4 must be below the pair cutoff 3"),
                                         ("lammps.neighbor_skin=1e300", "neighbor_skin = 1e\\+300 must be shorter")])
def test_lammps_lengths_are_bounded_by_the_scenes_own(text, match):
    with pytest.raises(InputError, match=match):
        load_scene("free-expansion", ["n=1024", text])


# ---- 3. memory from every size parameter, against the real limit ------------------------------------------------

# exact particle counts of the built-in scene files, from their comments: penetration 240 x 20 plate + the ball,
# heat-conduction nx ny = 48 x 8, shock-tube columns -100..150 (251) x 8 rows, solid-block (60 / 1)^2
EXACT_COUNTS = {"penetration": 4801, "heat-conduction": 384, "shock-tube": 2008, "solid-block": 3600}


@pytest.mark.parametrize("name", sorted(builtin_scenes()))
def test_size_estimates_bound_the_built_scenes(name):
    scene = load_scene(name)
    particles, neighbours = get_builder(scene.builder).size_estimate(scene.parameters)
    assert particles >= scene.particles.n and neighbours >= 2
    if name in EXACT_COUNTS:
        assert particles == EXACT_COUNTS[name] == scene.particles.n


def test_shock_tube_equal_mass_estimate_bounds_the_coarser_lattice():
    scene = load_scene("shock-tube", ["layout=equal-mass"])
    assert get_builder("shock-tube").size_estimate(scene.parameters)[0] >= scene.particles.n


@pytest.mark.parametrize("name, text", [("penetration", "half_width=1e6"), ("heat-conduction", "nx=100000000"),
                                        ("shock-tube", "spacing=1e-5"), ("solid-block", "spacing=1e-4"),
                                        ("penetration", "thickness=1e300"), ("heat-conduction", "ny=10**400"),
                                        ("spam-column", "n=409600000000")])
def test_memory_is_checked_before_anything_is_built(name, text, monkeypatch):
    builder = get_builder(read_scene_file(name)[1]["scene"])

    def must_not_build(params):
        raise AssertionError("built before the memory check")

    monkeypatch.setattr(builder, "build", must_not_build)
    text = text.replace("10**400", "1" + "0" * 400)
    with pytest.raises(InputError, match="memory|particle count"):
        load_scene(name, [text])


def test_neighbours_beyond_the_covered_count_add_memory():
    # 4096 B up to 120 neighbours (measured 1.2 kB at 113), 64 B for each further one (measured 33 B)
    assert estimated_bytes(1000, 30) == estimated_bytes(1000, 120) == 1000 * BYTES_PER_PARTICLE
    assert estimated_bytes(1000, 620) == 1000 * (BYTES_PER_PARTICLE + 500 * 64)
    assert estimated_bytes(math.inf) == math.inf


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


GiB = 2**30


def fake_system(tmp_path, cgroup_line: str, files: dict, available_gib: float = 8.0):
    meminfo = write(tmp_path / "meminfo", f"MemTotal: 99999999 kB\nMemAvailable: {int(available_gib * 2**20)} kB\n")
    proc = write(tmp_path / "cgroup", cgroup_line + "\n")
    for rel, text in files.items():
        write(tmp_path / "fs" / rel, text)
    return dict(meminfo=meminfo, status=tmp_path / "no-status", proc_cgroup=proc, cgroup_root=tmp_path / "fs")


def test_meminfo_alone_sets_the_limit(tmp_path):
    paths = fake_system(tmp_path, "0::/", {})
    assert memory_limit(**paths) == (8 * GiB, "the machine's available memory")


def test_cgroup_v2_max_less_current(tmp_path):
    paths = fake_system(tmp_path, "0::/user.slice/job", {"user.slice/job/memory.max": f"{GiB}\n",
                                                         "user.slice/job/memory.current": f"{GiB // 4}\n"})
    have, source = memory_limit(**paths)
    assert have == 3 * GiB // 4 and "user.slice/job/memory.max" in source


def test_cgroup_v2_a_tighter_parent_wins_and_max_is_no_limit(tmp_path):
    paths = fake_system(tmp_path, "0::/a/b", {"a/b/memory.max": "max\n", "a/b/memory.current": "5\n",
                                              "a/memory.max": f"{2 * GiB}\n", "a/memory.current": f"{GiB}\n"})
    assert memory_limit(**paths)[0] == GiB
    paths = fake_system(tmp_path / "2", "0::/a", {"a/memory.max": "max\n", "a/memory.current": "5\n"})
    assert cgroup_headroom(paths["proc_cgroup"], paths["cgroup_root"]) is None


def test_cgroup_v1_limit_less_usage_and_its_no_limit_value(tmp_path):
    line = "12:pids:/x\n4:memory:/docker/abc\n0::/"
    paths = fake_system(tmp_path, line, {"memory/docker/abc/memory.limit_in_bytes": f"{2 * GiB}\n",
                                         "memory/docker/abc/memory.usage_in_bytes": f"{GiB // 2}\n"})
    have, source = memory_limit(**paths)
    assert have == 3 * GiB // 2 and "memory.limit_in_bytes" in source
    paths = fake_system(tmp_path / "2", line, {"memory/docker/abc/memory.limit_in_bytes": "9223372036854771712\n",
                                               "memory/docker/abc/memory.usage_in_bytes": "1\n"})
    assert memory_limit(**paths) == (8 * GiB, "the machine's available memory")


def test_check_memory_names_the_limit_that_refuses(tmp_path):
    with pytest.raises(InputError, match=r"needs about 2 GiB of memory; this process can have 1 GiB \(cgroup x\)"):
        check_memory("scene s", 2 * GiB, (GiB, "cgroup x"))
    with pytest.raises(InputError, match="more memory than a number can count"):
        check_memory("scene s", math.inf, (GiB, "cgroup x"))
    check_memory("scene s", GiB, (GiB, "cgroup x"))


RLIMIT_CHILD = textwrap.dedent("""
    import resource, sys
    import numpy as np
    from twoview.errors import InputError
    from twoview.resources import _status_bytes, memory_limit
    from twoview.scenes import load_scene
    which = getattr(resource, sys.argv[1])
    field = {"RLIMIT_AS": "VmSize", "RLIMIT_DATA": "VmData"}[sys.argv[1]]
    held = np.empty(2**27)  # 1 GiB of address space, untouched: in use by the limit's count, not resident
    used = _status_bytes("/proc/self/status", field)
    assert used > 2**30
    resource.setrlimit(which, (used + 300 * 2**20, resource.getrlimit(which)[1]))
    print(memory_limit()[1])
    try:
        load_scene("penetration", ["spacing=0.1"])  # 1200 x 100 plate particles: about 0.46 GiB
    except InputError as err:
        print(err)
    print("rss", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
""")


@pytest.mark.parametrize("limit", ["RLIMIT_AS", "RLIMIT_DATA"])
def test_a_soft_rlimit_is_the_limit(limit):
    out = subprocess.run([sys.executable, "-c", RLIMIT_CHILD, limit], capture_output=True, text=True, timeout=120)
    lines = out.stdout.splitlines()
    assert out.returncode == 0, out.stderr
    assert lines[0] == f"the soft {limit} limit"
    assert "120001 particles" in lines[1] and f"(the soft {limit} limit)" in lines[1], lines[1]


def test_rlimit_headroom_without_limits_is_none():
    soft_as = resource.getrlimit(resource.RLIMIT_AS)[0]
    soft_data = resource.getrlimit(resource.RLIMIT_DATA)[0]
    if resource.RLIM_INFINITY not in (soft_as,) or soft_data != resource.RLIM_INFINITY:
        pytest.skip("this process runs under an rlimit")
    assert rlimit_headroom() is None


REPRODUCERS = textwrap.dedent("""
    import resource
    from twoview.cli import main
    for name, text in (("penetration", "half_width=1e6"), ("heat-conduction", "nx=100000000"),
                       ("shock-tube", "spacing=1e-5")):
        print(main(["show", name, "--set", text]))
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
""")


def test_the_reproducers_are_refused_without_allocating():
    # before: penetration half_width=1e6 built 8e7 particles (9.6 GiB resident on the test machine, 7.6 GB in the
    # report); now all three are refused from their estimates, the process staying at its import size
    out = subprocess.run([sys.executable, "-c", REPRODUCERS], capture_output=True, text=True, timeout=120)
    lines = out.stdout.split()
    assert lines[:3] == ["2", "2", "2"], out.stderr
    assert int(lines[3]) < 1 * GiB
    assert out.stderr.count("twoview: error: ") == 3 and "memory" in out.stderr


# ---- 4. typed errors from the Python API ------------------------------------------------------------------------

PATHS = [None, 42, 2.5, True, b"bytes", ["x"], {"a": 1}, object(), ""]
INT_VALUES = [None, "2", 2.5, True, b"2", ["x"], object(), float("nan"), -5]
BOOLS = [None, 42, 2.5, "yes", b"", ["x"], object(), float("nan"), -5]


def api_cases(tmp: Path, good, run_dir: Path):
    """(function, args, kwargs, the argument the message must name) for wrong values of every argument of every
    public function; ``out`` folders are fresh ones, none of which may be made."""
    out = iter(tmp / f"out{k}" for k in range(10**6))
    c = []
    c += [("scene", (v,), {}, "spec") for v in [None, 42, 2.5, True, b"chain", ["chain"], {}, object()]]
    c += [("scene", ("chain",), {"lammps": v}, "lammps") for v in [42, "table", ["potential"], object(), True, {1: 2}]]
    c += [("scene", ("chain",), {"sets": v}, "sets") for v in [42, "n=8", [1], object(), True, {"n": 8}]]
    c += [("scene", ("chain",), {"n": v}, "n") for v in [None, "8", 8.5, True, b"8", ["x"], {}, object(), math.nan]]
    c += [("scene", ("chain",), {"dt": v}, "dt")
          for v in [None, "0.1", True, b"", [0.1], object(), math.nan, math.inf, -5, 0]]
    c += [("scene", ("chain",), {"steps": v}, "steps") for v in [None, "10", 10.5, True, [10], -5, 0]]
    c += [("scene", ("chain",), {"mode": v}, "mode") for v in [None, 1, 2.5, True, b"1", ["1"]]]
    c += [("scene", ("chain",), {"lammps": {"potential": v}}, "potential") for v in [None, 5, "exactly", True]]
    c += [("scene", ("chain",), {"lammps": {"atom_sort": v}}, "atom_sort") for v in [None, 1, "true", 2.5, ["x"]]]
    c += [("run", (v, "reference", next(out)), {}, "scene") for v in [None, 42, "chain", object(), run_dir]]
    c += [("run", (good, v, next(out)), {}, "engine") for v in [None, 42, "gromacs", True, b"lammps", ["lammps"]]]
    c += [("run", (good, "reference", v), {}, "out") for v in PATHS]
    c += [("run", (good, "lammps", next(out)), {"np_ranks": v}, "np_ranks") for v in INT_VALUES + [0]]
    c += [("run", (good, "lammps", next(out)), {"threads": v}, "threads") for v in INT_VALUES[1:] + [0]]
    c += [("run", (good, "reference", next(out)), {"checkpoint_every": v}, "checkpoint_every") for v in INT_VALUES]
    c += [("run", (good, "reference", next(out)), {k: v}, k) for k in ("progress", "integrator_fixed") for v in BOOLS]
    c += [("open_run", (v,), {}, "path") for v in PATHS]
    c += [("compare", (v, run_dir), {}, "a") for v in PATHS] + [("compare", (run_dir, v), {}, "b") for v in PATHS]
    c += [("compare", (run_dir, run_dir), {"out": v}, "out") for v in PATHS[1:]]
    c += [("validate", (v, next(out)), {}, "spec") for v in [None, 42, 2.5, True, b"chain", ["chain"], object()]]
    c += [("validate", ("chain", v), {}, "out") for v in PATHS]
    c += [("validate", ("chain", next(out)), {"sets": v}, "sets") for v in [42, "n=8", [1], object(), True]]
    c += [("validate", ("chain", next(out)), {k: v}, k) for k in ("quick", "progress") for v in BOOLS]
    return c


def test_every_public_function_types_its_arguments(tmp_path):
    # before: of these 202 cases 85 raised TypeError or AttributeError and 55 were accepted (negative ranks and
    # checkpoint intervals, quick=nan, n="8"); now every one is an InputError naming the argument
    good = tv.scene("chain", steps=10)
    run_dir = tmp_path / "good"
    tv.run(good, engine="reference", out=run_dir)
    cases = api_cases(tmp_path, good, run_dir)
    assert len(cases) >= 200
    escaped = []
    for fn, args, kwargs, arg in cases:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                getattr(tv, fn)(*args, **kwargs)
            escaped.append((fn, arg, "accepted"))
        except InputError as err:
            if arg not in str(err) or len(str(err).splitlines()) != 1:
                escaped.append((fn, arg, str(err)))
        except Exception as err:  # noqa: BLE001 - what the test looks for
            escaped.append((fn, arg, f"{type(err).__name__}: {err}"))
    assert escaped == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good"], "a refused call wrote its output"


@pytest.mark.parametrize("kwargs", [{"lammps": "table"}, {"n": "8"}, {"spacing": 1e-4}])
def test_the_reported_api_cases_are_input_errors(kwargs):
    name = "penetration" if "spacing" in kwargs else "chain"
    with pytest.raises(InputError, match="lammps|n must be|memory"):
        tv.scene(name, **kwargs)
    with pytest.raises(InputError, match="spec"):
        tv.scene(None)


def test_keyword_values_win_over_sets():
    s = tv.scene("chain", sets=["n=12", "dt=0.5"], n=10, dt=0.02)
    assert s.particles.n == 10 and s.run.dt == 0.02
    with pytest.raises(InputError, match="both time and steps"):
        tv.scene("chain", time=1.0, steps=10)
