"""Command line: ``twoview COMMAND ...``.  Thin: parse, call one workflow, print.

Exit codes: 0 ok; 1 engine failure or a failed validation; 2 bad input
(one line on stderr, nothing written); 3 a run that became unstable.
"""

from __future__ import annotations

import argparse
import functools
import os
import signal
import threading
import sys
import warnings
from pathlib import Path

from . import __version__
from .comparison import compare_to_dir
from .engines.lammps.deck import write_deck
from .engines.lammps.deck_manifest import write_manifest
from .errors import InputError, PolicyWarning, TwoviewError, TwoviewWarning
from .rundir import check_output_dir, staged
from .scene.loader import scene_to_toml
from .scenes import builtin_scenes, load_scene
from .workflows.analysis import entropy_workflow, fields_workflow, partition_workflow, run_h
from .workflows.check import check_run
from .workflows.collect import collect
from .workflows.column import column_workflow
from .workflows.fanout import check_jobs
from .workflows.penetration import penetration_workflow, run_and_draw
from .workflows.spam_column import spam_column_workflow
from .workflows.interpenetration import interpenetration_workflow
from .workflows.run import prepare, resume_run, run_scene
from .workflows.scaling_study import run_scaling_study
from .workflows.size_study import DEFAULT_SIZES, run_size_study
from .workflows.stability_study import run_stability_study
from .workflows.table_study import run_table_study
from .workflows.timestep_study import run_study
from .workflows.validate import validate
from .workflows.validate_all import validate_all

EPILOG_RUN = """examples:
  twoview run chain --engine reference -o out/chain-rk4
  twoview run chain --engine lammps --dt 0.04 -o out/chain-lammps
  twoview run chain --engine lammps --np 2 --set mode=all -o out/chain-np2
exit codes: 0 ok, 1 engine failure, 2 bad input, 3 run became unstable (summary.json says where),
4 run interrupted or its outputs incomplete, 130 stopped by Ctrl-C"""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message):
        self.exit(2, f"twoview: error: {message} (see {self.prog} --help)\n")


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number greater than 0, got {text!r}")
    return v


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return v


def _float_list(text: str) -> list[float]:
    return [_positive_float(t) for t in text.replace(" ", ",").split(",") if t]


def _int_list(text: str) -> list[int]:
    return [_positive_int(t) for t in text.replace(" ", ",").split(",") if t]


def _time_list(text: str) -> list[float]:
    out = []
    for t in text.replace(" ", ",").split(","):
        if t:
            try:
                v = float(t)
            except ValueError:
                raise argparse.ArgumentTypeError(f"expected numbers, got {t!r}") from None
            if not v >= 0 or v == float("inf"):
                raise argparse.ArgumentTypeError(f"expected times of at least 0, got {t!r}")
            out.append(v)
    return out


def _scene_options(p: argparse.ArgumentParser, run_controls: bool = True) -> None:
    p.add_argument("scene", metavar="SCENE", help="built-in scene name (see `twoview scenes`) or path to a .toml file")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene parameter or setting (repeatable), e.g. --set mode=all --set title='...'")
    if run_controls:
        p.add_argument("--integrator", choices=("rk4", "verlet"), help="time integrator (default: the scene's; "
                       "the lammps engine runs an rk4 scene with verlet, and says so)")
        p.add_argument("--dt", type=_positive_float, help="timestep")
        g = p.add_mutually_exclusive_group()
        g.add_argument("--time", type=_positive_float, help="duration (steps = round(time/dt))")
        g.add_argument("--steps", type=_positive_int, help="number of steps")
        p.add_argument("--thermo-every", type=_positive_int, metavar="N", help="thermo.csv row every N steps (default 1)")
        p.add_argument("--dump-every", type=_positive_int, metavar="N", help="traj.dump frame every N steps")


def build_parser() -> Parser:
    top = Parser(prog="twoview", description="Particle simulations from Hoover's 'Computational Physics with "
                 "Particles' as scenes, run on LAMMPS and on a NumPy reference integrator, and compared.")
    top.add_argument("--version", action="version", version=f"twoview {__version__}")
    top.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    quiet = argparse.ArgumentParser(add_help=False)
    quiet.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="no progress display")
    sub = top.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    _add = sub.add_parser
    sub.add_parser = lambda *a, **k: _add(*a, parents=[quiet], **k)
    sub.required = True

    sub.add_parser("scenes", help="list the built-in scenes", description="List the built-in scenes, one a line.")

    p = sub.add_parser("show", help="print the resolved scene", description="Print the fully resolved scene as TOML.")
    _scene_options(p)

    p = sub.add_parser("deck", help="write a LAMMPS run directory only",
                       description="Write in.lmp, data.lmp and scene.toml into DIR. The deck runs unchanged with "
                       "`lmp -in in.lmp` (or `mpiexec -np N lmp -in in.lmp`) in DIR and writes thermo.csv and "
                       "traj.dump; `twoview collect DIR` then adds summary.json.")
    _scene_options(p)
    p.add_argument("--threads", type=_positive_int, metavar="N",
                   help="OpenMP threads per MPI rank, written into in.lmp (package omp N, suffix omp); the job "
                        "script's --cpus-per-task")
    p.add_argument("--np", type=_positive_int, default=1, metavar="N",
                   help="MPI ranks the deck is run on: the job script's --ntasks (default 1)")
    _slurm_options(p, "DIR/job.slurm", "also write DIR/job.slurm, a batch script for sbatch: srun (or mpiexec) lmp "
                   "-in in.lmp, then twoview collect .")
    p.add_argument("--slurm-resumable", action="store_true",
                   help="(implies --slurm) job.slurm runs the scene in-process, `twoview run scene.toml --engine "
                        "lammps --checkpoint-every K -o run`, and continues after a wall-time limit: at Slurm's "
                        "warning signal the run stops at its last checkpoint, the job requeues itself and goes on "
                        "with `twoview resume run`. One rank; not for the SPH and solid decks. Without it, a bare "
                        "lmp deck cannot continue after its limit (it writes no restart files): the job stops "
                        "LAMMPS and collects the run as interrupted")
    p.add_argument("--checkpoint-every", type=_positive_int, metavar="K",
                   help="with --slurm-resumable: steps between checkpoints (default: a twentieth of the run)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="new directory to write")

    p = sub.add_parser("run", help="run a scene on one engine", description="Run a scene and write a run directory "
                       "(summary.json, thermo.csv, traj.dump, scene.toml).", epilog=EPILOG_RUN,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _scene_options(p)
    p.add_argument("--engine", required=True, choices=("lammps", "reference"))
    p.add_argument("--np", type=_positive_int, default=1, metavar="N",
                   help="MPI ranks for the lammps engine (runs `mpiexec -np N lmp -in in.lmp`); at most the "
                        "number of cores unless --oversubscribe")
    p.add_argument("--threads", type=_positive_int, metavar="N",
                   help="OpenMP threads per MPI rank for the lammps engine (LAMMPS's OPENMP package; the same as "
                        "--set lammps.threads=N); --np times --threads at most the number of cores unless "
                        "--oversubscribe")
    p.add_argument("--oversubscribe", action="store_true", help="allow --np (times --threads) above the number of "
                   "cores")
    p.add_argument("--checkpoint-every", type=_positive_int, metavar="N", default=0,
                   help="write a checkpoint every N steps (reference engine); a run stopped by Ctrl-C, SIGTERM or "
                        "SIGKILL then continues with `twoview resume DIR`, to the same result bit for bit")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="new directory to write")

    p = sub.add_parser("collect", help="add summary.json to a deck run by bare lmp",
                       description="Make a run directory written by `twoview deck` and run with `lmp -in in.lmp` "
                       "(or mpiexec) complete, by adding summary.json. The folder's scene and deck files must be "
                       "those deck.json records (else exit 2); ranks, threads and wall time are read from "
                       "log.lammps, and a log of another rank count than --expect-ranks, of several LAMMPS copies, "
                       "or with LAMMPS's ERROR gives status error (exit 1) with what the log says.")
    p.add_argument("run_dir", metavar="DIR")
    p.add_argument("--expect-ranks", type=_positive_int, metavar="N",
                   help="the MPI ranks the deck was launched on (a job's --ntasks): status error unless log.lammps "
                        "shows one run on N ranks")

    p = sub.add_parser("resume", help="continue a stopped run that wrote checkpoints",
                       description="Continue a run started with --checkpoint-every and stopped by Ctrl-C, SIGTERM "
                       "or SIGKILL, from its last checkpoint, into the DIR it was started for. The outputs equal "
                       "those of the uninterrupted run, bit for bit (reference engine).")
    p.add_argument("out", metavar="DIR", help="the -o of the stopped run")

    p = sub.add_parser("check", help="verify a run directory against its summary.json",
                       description="Verify a run directory: every file listed in summary.json present with its "
                       "recorded size and sha256, no file added, every thermo.csv row and traj.dump frame of the "
                       "recorded steps, LAMMPS's closing log line, and a status that agrees with them. Exit code 0 "
                       "when all holds, 1 with one line per problem otherwise, 2 if DIR is not a run directory.")
    p.add_argument("run_dir", metavar="DIR")

    p = sub.add_parser("compare", help="compare two runs of one scene",
                       description="Trajectory (float64, minimum image) and energy comparison of two run "
                       "directories: comparison.json and comparison.png.")
    p.add_argument("dir_a", metavar="DIR_A")
    p.add_argument("dir_b", metavar="DIR_B")
    p.add_argument("-o", "--out", metavar="DIR", help="new directory to write (default: comparison-A-vs-B)")

    p = sub.add_parser("study", help="speed/accuracy studies", description="Studies that run a scene many times.")
    ssub = p.add_subparsers(dest="study", metavar="STUDY", parser_class=Parser)
    _sadd = ssub.add_parser
    ssub.add_parser = lambda *a, **k: _sadd(*a, parents=[quiet], **k)
    ssub.required = True
    q = ssub.add_parser("timestep", help="energy error and cost against dt for every engine/integrator pair",
                        description="Run reference/rk4, reference/verlet and lammps/verlet over a list of dt; write "
                        "study.json (rows and fitted slopes of log error vs log dt) and figures.")
    _scene_options(q, run_controls=False)
    q.add_argument("--dt", required=True, type=_float_list, metavar="LIST", help="comma-separated timesteps")
    q.add_argument("--time", type=_positive_float, help="horizon: duration of every run (default: the scene's "
                   "suggested horizon for chaotic scenes, else its duration); a whole number of steps of every dt")
    _jobs_options(q, "run the runs")
    _slurm_options(q, "DIR/study.slurm", "run nothing here: write DIR/study.slurm, a job array of one task per run "
                   "(`twoview study run-point DIR I`); `twoview study collect DIR` then writes study.json")
    q.add_argument("-o", "--out", required=True, metavar="DIR")

    q = ssub.add_parser("stability", help="the largest stable dt of every engine/integrator pair, by bisection",
                        description="Bracket and bisect the largest dt at which a run of a fixed number of steps "
                        "stays stable (finite, energy within 100%% of its scale, no atoms lost), for reference/rk4, "
                        "reference/verlet and lammps/verlet; the chain's limits from linear stability theory are "
                        "reported beside the measured ones. study.json (rows: engine, integrator, max_stable_dt, "
                        "theory_dt, runs) and stability.png.")
    _scene_options(q, run_controls=False)
    q.add_argument("--steps", type=_positive_int, help="steps per trial (default: the scene's, e.g. 5000 for chain)")
    q.add_argument("--runs", type=_positive_int, default=24, help="at most this many trials per pair (default 24)")
    _jobs_options(q, "bisect the pairs", " (each pair's trials run in turn, so at most 3 at once)")
    q.add_argument("-o", "--out", required=True, metavar="DIR")

    q = ssub.add_parser("scaling", help="cost per step against N (both engines) and MPI ranks (LAMMPS)",
                        description="Seconds per step without output against N for the reference engine and for "
                        "LAMMPS on 1 and 2 MPI ranks and on 2 OpenMP threads of one rank, with the fitted exponent "
                        "of cost ~ N^p: study.json, scaling.png.")
    _scene_options(q, run_controls=False)
    q.add_argument("--n", type=_int_list, required=True, metavar="LIST", help="particle numbers, e.g. 1024,4096,16384,65536")
    q.add_argument("--steps", type=_positive_int, default=50, help="timed steps per measurement (default 50)")
    q.add_argument("--ranks", type=_int_list, default=[1, 2], metavar="LIST", help="MPI ranks for LAMMPS (default 1,2)")
    q.add_argument("--threads", type=_int_list, default=[2], metavar="LIST",
                   help="OpenMP threads of one LAMMPS rank, measured beside the ranks (default 2; 1: none)")
    q.add_argument("-o", "--out", required=True, metavar="DIR")

    q = ssub.add_parser("table", help="tabulated potentials against the exact expression: error, cost, advice",
                        description="LAMMPS's tabulated forces against the exact ones on the scene's lattice and a "
                        "disordered configuration, for each number of points, linear/spline and r/rsq spacing; the "
                        "cost per step; and the cheapest table within --tolerance: study.json, table.png.")
    _scene_options(q, run_controls=False)
    q.add_argument("--points", type=_int_list, default=[100, 1000, 10000, 100000], metavar="LIST")
    q.add_argument("--tolerance", type=_positive_float, default=1e-6,
                   help="largest accepted max |dF| / rms |F| (default 1e-6)")
    q.add_argument("-o", "--out", required=True, metavar="DIR")

    q = ssub.add_parser("sizes", help="the scene at several particle numbers: entropy curves (Fig. 7)",
                        description="Run the scene at each N (its default duration, e.g. two sound-traversal "
                        "times) and draw the entropy increase against t / traversal time per N (Fig. 7 analogue): "
                        "study.json, fig7.png.")
    _scene_options(q, run_controls=False)
    q.add_argument("--n", type=_int_list, default=None, metavar="LIST",
                   help="comma-separated particle numbers (default 1024,2304,4096,9216,16384)")
    q.add_argument("--engine", choices=("lammps", "reference"), default="lammps")
    q.add_argument("--integrator", choices=("rk4", "verlet"), help="default: verlet on lammps, the scene's on reference")
    _jobs_options(q, "run the sizes", " (wall_seconds and atom_steps_per_second are then measured side by side)")
    q.add_argument("-o", "--out", required=True, metavar="DIR")

    q = ssub.add_parser("run-point", help="run one point of a study written with --slurm (an array task)",
                        description="Run point INDEX of the study in DIR (written by `twoview study timestep ... "
                        "--slurm`) into DIR/runs/<point>: what array task INDEX of study.slurm does.")
    q.add_argument("study_dir", metavar="DIR")
    q.add_argument("index", type=int, metavar="INDEX")

    q = ssub.add_parser("collect", help="assemble study.json of a study written with --slurm",
                        description="Write study.json, the figures and advice.txt of the study in DIR from its "
                        "finished points, as the direct study would; refused (exit 2, naming them) while points "
                        "are missing or failed.")
    q.add_argument("study_dir", metavar="DIR")

    p = sub.add_parser("fields", help="smooth-particle field averages of a run on a grid (Fig. 6)",
                       description="Density, velocity, kinetic energy and temperature (the thermal fluctuation "
                       "<v^2> - <v>^2) averaged with Lucy's weight on a G x G grid at chosen times: fields.npz, "
                       "fields.json, a contour figure per time and fig6.png (above/below-average regions).")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--grid", type=_positive_int, default=64, metavar="G", help="grid points per axis (default 64)")
    p.add_argument("--times", type=_time_list, metavar="LIST", help="times to sample (nearest frames; default: 5 "
                   "evenly spread)")
    p.add_argument("--h", type=_positive_float, help="weight-function range (default: the scene's h, else 3)")
    p.add_argument("-o", "--out", required=True, metavar="DIR")

    p = sub.add_parser("entropy", help="entropy against time for a run (Fig. 7)",
                       description="S/Nk = ln(V T) from the local thermal fluctuation, particle-based and "
                       "cell-based, and the total-kinetic-energy variant: entropy.json, entropy.png.")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--every", type=_positive_int, default=1, metavar="K", help="use every K-th frame")
    p.add_argument("--h", type=_positive_float, help="weight-function range (default: the scene's h, else 3)")
    p.add_argument("-o", "--out", required=True, metavar="DIR")

    p = sub.add_parser("partition", help="energy partition K/N and Phi/N against time, with the plateau",
                       description="K/N and Phi/N from thermo.csv, the plateau (mean and spread over the last "
                       "quarter of the run) and the mean-field values: partition.json, partition.png.")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("-o", "--out", required=True, metavar="DIR")

    p = sub.add_parser("interpenetration", help="mixing of the two labelled sets against time, and Fig. 8",
                       description="For runs whose particles carry two labels (types 1 and 2, e.g. "
                       "spam-free-expansion's quadrants): the interpenetration (mass-weighted mixing entropy on "
                       "cells about h wide, / ln 2) against time, interpenetration.json, and fig8.png with the final "
                       "positions of each run. Give the conventional and the Monaghan's-trick runs for Fig. 8.")
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    p.add_argument("-o", "--out", required=True, metavar="DIR")

    p = sub.add_parser("column", help="column measurements: md-column (Fig. 9) or spam-column sizes (Fig. 10)",
                       description="For a run of md-column: the equilibrated height and density profile (with the "
                       "cold-lattice hydrostatic estimate), the lattice sound speed, the lateral front speed after the "
                       "release, internal voids and evaporated particles against time: column.json and fig9.png. "
                       "For one or more runs of spam-column (one per size, e.g. n = 640, 2560, 10240): the "
                       "equilibrated density against the exact hydrostatic profile, the tensile and "
                       "positive-pressure regions at the release and 10 and 20 after it, the overlap of the "
                       "tensile regions of successive sizes, and the fraction of paired or chained particles: "
                       "column.json, fig10.png and hydrostatic.png.")
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    p.add_argument("--times", type=_time_list, metavar="LIST", help="md-column snapshot times (default: five over the "
                   "collapse)")
    p.add_argument("-o", "--out", required=True, metavar="DIR")

    p = sub.add_parser("penetration", help="the ball and plate of penetration runs: Fig. 11 analogue, histories",
                       description="For penetration runs (Hoover 2007, Fig. 11), e.g. one per engine: the ball's "
                       "velocity and depth and the plate's deflection and plastic zone at t = 4, 12, 20, the ball's "
                       "histories compared pairwise, fig11.png (the plate coloured by plastic strain, one column per "
                       "run) and history.png, with penetration.json. Without RUN_DIR, first runs the scene on both "
                       "engines into OUT/reference and OUT/lammps (--set and --quick apply) and writes the figures "
                       "into OUT/figures.", epilog="examples:\n  twoview penetration --quick -o out/fig11\n"
                       "  twoview penetration out/ref out/lmp -o out/fig11", formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dirs", nargs="*", metavar="RUN_DIR")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="scene parameters of the runs it makes (without RUN_DIR), e.g. --set spacing=1.0")
    p.add_argument("--quick", action="store_true", help="without RUN_DIR: the plate at spacing 1 (1200 particles, "
                   "a minute on each engine) instead of 0.5")
    p.add_argument("-o", "--out", required=True, metavar="DIR")

    p = sub.add_parser("validate", help="run a scene's validation cases (or every scene's: all) and write the report",
                       description="Run the validation cases of validation/<scene>.toml: report.json and a\n"
                       "self-contained report.html with figures. Exit code 1 if any check fails.\n\n"
                       "SCENE `all`: every scene that has a case, one after another, each into DIR/<scene>/ (as\n"
                       "`twoview validate SCENE` writes it); then DIR/index.html (one line per scene), DIR/junit.xml\n"
                       "(JUnit XML for CI) and DIR/suite.json. A scene that raises an error is recorded (its\n"
                       "traceback in DIR/<scene>/error.txt) and the others still run. Exit code 0 when every check\n"
                       "of every scene passed, 1 when any check failed or any scene raised an error, 2 for bad input\n"
                       "(e.g. an unknown name in --scenes).",
                       epilog="examples:\n  twoview validate chain -o out/chain-validation\n"
                       "  twoview validate all --quick -o out/validation\n"
                       "  twoview validate all --quick --scenes chain,sph-gas -o out/validation",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _scene_options(p, run_controls=False)
    p.add_argument("--quick", action="store_true", help="the small, fast variant of the cases (where the scene has one)")
    p.add_argument("--scenes", metavar="A,B", help="with `all`: only these scenes (comma-separated)")
    p.add_argument("-o", "--out", required=True, metavar="DIR")
    return top


def _slurm_options(p: argparse.ArgumentParser, script: str, slurm_help: str) -> None:
    """The options of a Slurm batch script (``twoview deck --slurm``, ``twoview study timestep --slurm``)."""
    g = p.add_argument_group("Slurm", f"with --slurm, {script} is written for sbatch; every value that goes into it "
                             "is checked first (bad values: exit 2, nothing written)")
    g.add_argument("--slurm", action="store_true", help=slurm_help)
    g.add_argument("--time-limit", metavar="TIME", help="#SBATCH --time, in Slurm's formats: MM, MM:SS, HH:MM:SS, "
                   "D-HH, D-HH:MM or D-HH:MM:SS (default: the partition's)")
    for name in ("partition", "account", "qos"):
        g.add_argument(f"--{name}", metavar="NAME", help=f"#SBATCH --{name}")
    g.add_argument("--sbatch", action="append", default=[], metavar="KEY=VALUE",
                   help="any other #SBATCH option (repeatable), e.g. --sbatch mem=4G or --sbatch exclusive")


def _jobs_options(p: argparse.ArgumentParser, what: str, note: str = "") -> None:
    p.add_argument("--jobs", type=int, default=1, metavar="N", help=f"{what} N at a time on a local process pool "
                   f"(default 1): study.json holds the same numbers, timings aside{note}; at most the number of "
                   "cores unless --oversubscribe")
    p.add_argument("--oversubscribe", action="store_true", help="allow --jobs above the number of cores")


def _slurm_request(args, wanted: bool):
    """The checked Slurm request of ``args``, None without --slurm; Slurm options without it are refused."""
    given = [f"--{k.replace('_', '-')}" for k in ("time_limit", "partition", "account", "qos", "sbatch")
             if getattr(args, k)]
    if not wanted:
        if given:
            raise InputError(f"{given[0]} applies with --slurm")
        return None
    from .workflows.slurm import slurm_request
    return slurm_request(args.time_limit, args.partition, args.account, args.qos, args.sbatch)


def _overrides(args) -> dict:
    return {"integrator": args.integrator, "dt": args.dt,
            "time": args.time, "steps": args.steps, "thermo_every": args.thermo_every,
            "dump_every": args.dump_every}


def _fixed(args) -> tuple[str, ...]:
    """The run settings the user gave explicitly (an engine's policy leaves them alone)."""
    keys = {a.split("=", 1)[0].strip().rpartition(".")[2] for a in args.sets}
    return ("integrator",) if args.integrator is not None or "integrator" in keys else ()


def _notes(notes) -> None:
    """Hold policy notes for the end of the command (main prints them), each once."""
    for note in notes or ():
        if note not in _PENDING_NOTES:  # a PolicyWarning may have brought it already
            _PENDING_NOTES.append(note)


def cmd_scenes(args) -> int:
    for name in builtin_scenes():
        s = load_scene(name)
        print(f"{name:20s} {s.particles.n:6d} particles, {s.dimension}D  {s.title}")
    return 0


def cmd_show(args) -> int:
    print(scene_to_toml(load_scene(args.scene, args.sets, _overrides(args))), end="")
    return 0


def _with_threads(args) -> None:
    """--threads N is --set lammps.threads=N."""
    if getattr(args, "threads", None):
        args.sets = [*args.sets, f"lammps.threads={args.threads}"]


def cmd_deck(args) -> int:
    slurm = _slurm_request(args, args.slurm or args.slurm_resumable)
    if args.checkpoint_every is not None and not args.slurm_resumable:
        raise InputError("--checkpoint-every applies with --slurm-resumable (a bare lmp deck writes no checkpoints)")
    check_output_dir(args.out)
    _with_threads(args)
    scene, notes = prepare(load_scene(args.scene, args.sets, _overrides(args)), "lammps", _fixed(args))
    deck = write_deck(scene)
    job = None
    if slurm is not None:
        from .workflows.slurm import deck_job
        job = deck_job(scene, slurm, args.out, ranks=args.np, resumable=args.slurm_resumable,
                       checkpoint_every=args.checkpoint_every)
    with staged(args.out) as stage:
        deck.write(stage)
        (stage / "scene.toml").write_text(scene_to_toml(scene))
        write_manifest(stage, ["scene.toml", "in.lmp", "data.lmp", *deck.files])
        if job is not None:
            (stage / "job.slurm").write_text(job)
            (stage / "job.slurm").chmod(0o755)
    _notes(notes)
    run = f"mpiexec -np {args.np} lmp -in in.lmp" if args.np > 1 else "lmp -in in.lmp"
    if job is None:
        print(f"wrote {args.out}/in.lmp and data.lmp; run with:  cd {args.out} && {run}")
    else:
        threads = int(scene.lammps.threads or 1)
        what = ("runs it with checkpoints into run/ and resumes" if args.slurm_resumable else
                f"runs srun --mpi=pmi2 --ntasks={args.np} --cpus-per-task={threads} lmp -in in.lmp, or {run} outside "
                f"Slurm, and collects with the {args.np}-rank check")
        print(f"wrote {args.out}/in.lmp, data.lmp and job.slurm ({what}); submit with:  sbatch {args.out}/job.slurm  "
              "(from any folder)")
    return 0


def cmd_run(args) -> int:
    if args.np > 1 and args.engine != "lammps":
        raise InputError("--np applies to the lammps engine only; the reference engine runs on one core")
    if args.threads and args.engine != "lammps":
        raise InputError("--threads applies to the lammps engine only; the reference engine runs on one core")
    cores = os.cpu_count() or 1
    if args.np > cores and not args.oversubscribe:
        raise InputError(f"--np {args.np} is more ranks than the {cores} cores of this machine; "
                         "add --oversubscribe to run them anyway")
    check_output_dir(args.out)
    _with_threads(args)
    scene = load_scene(args.scene, args.sets, _overrides(args))
    threads = scene.lammps.threads if args.engine == "lammps" else 1
    if args.np * threads > cores and not args.oversubscribe:
        raise InputError(f"--np {args.np} times {threads} threads is more than the {cores} cores of this machine; "
                         "add --oversubscribe to run them anyway")
    try:
        s = run_scene(scene, args.out, args.engine, ranks=args.np, progress=not args.quiet, fixed=_fixed(args),
                      checkpoint_every=args.checkpoint_every)
    except KeyboardInterrupt as err:
        if args.checkpoint_every:
            raise Resumable(args.out) from err
        raise
    return _report_run(args.out, s)


class Resumable(KeyboardInterrupt):
    """A run with checkpoints was stopped: it can be continued."""

    def __init__(self, out):
        super().__init__(out)
        self.out = out


def cmd_resume(args) -> int:
    try:
        s = resume_run(args.out, progress=not args.quiet)
    except KeyboardInterrupt as err:
        raise Resumable(args.out) from err
    return _report_run(args.out, s)


def _report_run(out, s) -> int:
    _notes(s.get("notes"))
    e = s["energy"]
    fmt = lambda v, f: "n/a" if v is None else format(v, f)  # noqa: E731
    print(f"{s['scene']} on {s['engine']}/{s['integrator']}: {s['steps_completed']} of {s['steps']} steps of "
          f"dt = {s['dt']:g} in {fmt(s['wall_seconds'], '.3g')} s; energy error final "
          f"{fmt(e['final_rel_error'], '.3e')}, max {fmt(e['max_abs_rel_error'], '.3e')}"
          + (f" (from step {s['energy_after_control']['from_step']}, after the kinetic-energy control: max "
             f"{fmt(s['energy_after_control']['max_abs_rel_error'], '.3e')})" if "energy_after_control" in s else "")
          + f"; status {s['status']} -> {out}")
    return _status_exit(s)


# exit status of a finished run by its status (argument errors exit 2 before any run)
STATUS_EXIT = {"ok": 0, "error": 1, "unstable": 3, "interrupted": 4}


def _status_exit(s: dict) -> int:
    for w in s.get("warnings", []):
        print(f"twoview: warning: {w}", file=sys.stderr)
    if s["status"] != "ok":
        print(f"twoview: {s['status']}: {s['message']}", file=sys.stderr)
    return STATUS_EXIT.get(s["status"], 1)


def cmd_collect(args) -> int:
    s = collect(args.run_dir, expect_ranks=args.expect_ranks)
    err = s["energy"]["final_rel_error"]
    print(f"wrote {args.run_dir}/summary.json: status {s['status']}, {s['steps_completed']} of {s['steps']} steps, "
          f"energy error final {'n/a' if err is None else format(err, '.3e')}")
    return _status_exit(s)


def cmd_check(args) -> int:
    s, problems = check_run(args.run_dir)
    for p in problems:
        print(f"twoview: check: {args.run_dir}: {p}", file=sys.stderr)
    n = len(s.get("files") or {})
    print(f"{args.run_dir}: {'verified' if not problems else f'{len(problems)} problem(s)'}; status {s['status']}, "
          f"{s.get('steps_completed')} of {s['steps']} steps, {n} files listed")
    return 0 if not problems else 1


def cmd_compare(args) -> int:
    out = args.out or f"comparison-{Path(args.dir_a).name}-vs-{Path(args.dir_b).name}"
    r = compare_to_dir(args.dir_a, args.dir_b, out)
    print(f"{r['n_frames_compared']} frames compared: max |dx| {r['max_position_difference']:.3e}, max |dv| "
          f"{r['max_velocity_difference']:.3e}, max |dE| {r['max_energy_difference']:.3e} -> {out}")
    return 0


def cmd_study(args) -> int:
    if args.study != "timestep":
        return {"sizes": cmd_sizes, "stability": cmd_stability, "scaling": cmd_scaling, "table": cmd_table,
                "run-point": cmd_study_point, "collect": cmd_study_collect}[args.study](args)
    slurm = _slurm_request(args, args.slurm)
    check_jobs(args.jobs, args.oversubscribe)
    if slurm is not None:
        if args.jobs != 1:
            raise InputError("--jobs runs the points here; with --slurm they run as array tasks: give one of them")
        from .workflows.study_array import write_study_array
        plan = write_study_array(args.scene, args.sets, args.dt, args.out, slurm, time=args.time)
        k = len(plan["points"])
        print(f"wrote {args.out}/study.slurm: a job array of {k} runs (tasks 0-{k - 1}); submit with:  cd {args.out} "
              "&& sbatch study.slurm,  then, in that folder:  twoview study collect .")
        return 0
    s = run_study(args.scene, args.sets, args.dt, args.out, time=args.time, progress=not args.quiet,
                  jobs=args.jobs)
    return _print_timestep_study(s, args.out)


def cmd_study_point(args) -> int:
    from .workflows.study_array import run_study_point
    point, s = run_study_point(args.study_dir, args.index, progress=not args.quiet)
    print(f"point {point['index']} ({point['tag']}): {s['status']}, {s['steps_completed']} of {s['steps']} steps "
          f"-> {args.study_dir}/runs/{point['tag']}")
    return 0 if s["status"] in ("ok", "unstable") else _status_exit(s)  # an unstable dt is a measured result


def cmd_study_collect(args) -> int:
    from .workflows.study_array import collect_study
    return _print_timestep_study(collect_study(args.study_dir), args.study_dir)


def _print_timestep_study(s, out) -> int:
    for r in s["rows"]:
        print(f"{r['engine']:9s} {r['integrator']:6s} dt={r['dt']:<8g} max rel error {r['max_abs_rel_error']:.3e}  "
              f"{r['force_evaluations']:8d} force evals  {r['wall_seconds']:.3g} s  {r['status']}")
    print("slopes of log energy error vs log dt: " + ", ".join(
        f"{k} {v:.3f}" if v is not None else f"{k} n/a" for k, v in s["slopes"].items()))
    cx = s["crossover"]["max_abs_rel_error"]
    if cx:
        print(f"RK4 is cheaper than Verlet (reference engine, force evaluations) below an energy error of {cx['error']:.2g}")
    for line in s["advice"]:
        print(line)
    print(f"-> {out}/study.json")
    return 0


def _validate_suite(args) -> int:
    if args.sets:
        raise InputError("--set applies to one scene's validation; `twoview validate all` runs every case as it is")
    s = validate_all(args.out, args.scenes, quick=args.quick, progress=not args.quiet)
    for entry in s["scenes"]:
        rec = entry["record"]
        if rec is None:
            print(f"ERROR {entry['scene']}: {entry['error']} (traceback in {args.out}/{entry['error_file']})")
        else:
            for c in rec["checks"]:
                if not c["passed"]:
                    print(f"FAILED {entry['scene']} {c['name']}: {c['value']} (passes when {c['condition']})")
    good = sum(e["verdict"] == "passed" for e in s["scenes"])
    print(f"validate all: {good} of {s['n_scenes']} scenes passed; {s['n_checks'] - s['n_failed']} of "
          f"{s['n_checks']} checks passed, {s['n_errors']} scene errors -> {args.out}/index.html, {args.out}/junit.xml")
    return 0 if s["passed"] else 1


def cmd_validate(args) -> int:
    if args.scene == "all":
        return _validate_suite(args)
    if args.scenes is not None:
        raise InputError("--scenes is for `twoview validate all`")
    r = validate(args.scene, args.out, args.sets, progress=not args.quiet, quick=args.quick)
    if args.quick and not r["quick"]:
        print(f"twoview: note: {r['scene']} has no --quick variant; the full validation ran", file=sys.stderr)
    for c in r["checks"]:
        if not c["passed"]:
            print(f"FAILED {c['name']}: {c['value']} (passes when {c['condition']})")
    print(f"{r['scene']}: {r['n_checks'] - r['n_failed']} of {r['n_checks']} checks passed -> "
          f"{args.out}/report.html")
    return 0 if r["passed"] else 1


def cmd_stability(args) -> int:
    s = run_stability_study(args.scene, args.sets, args.out, steps=args.steps, max_runs=args.runs,
                            progress=not args.quiet, jobs=check_jobs(args.jobs, args.oversubscribe))
    for r in s["rows"]:
        theory = f", theory {r['theory_dt']:.6g}" if r["theory_dt"] else ""
        print(f"{r['engine']}/{r['integrator']}: largest stable dt {r['max_stable_dt']}, first unstable "
              f"{r['first_unstable_dt']}{theory} ({r['runs']} runs)")
    print(f"-> {args.out}/study.json")
    return 0


def cmd_scaling(args) -> int:
    s = run_scaling_study(args.scene, args.sets, args.n, args.out, steps=args.steps, ranks=tuple(args.ranks),
                          threads=tuple(t for t in args.threads if t > 1),
                          progress=not args.quiet)
    print("fitted exponents of cost ~ N^p: " + ", ".join(f"{k} {v:.3f}" for k, v in s["exponents"].items() if v))
    print(f"-> {args.out}/study.json")
    return 0


def cmd_table(args) -> int:
    s = run_table_study(args.scene, args.sets, args.out, points=tuple(args.points), tolerance=args.tolerance,
                        progress=not args.quiet)
    print(s["advice"])
    print(f"-> {args.out}/study.json")
    return 0


def cmd_sizes(args) -> int:
    s = run_size_study(args.scene, args.sets, args.n or DEFAULT_SIZES, args.out, engine=args.engine,
                       integrator=args.integrator, progress=not args.quiet,
                       jobs=check_jobs(args.jobs, args.oversubscribe))
    for r in s["rows"]:
        print(f"N = {r['n']:6d}: {r['steps']} steps in {r['wall_seconds']:.3g} s ({r['atom_steps_per_second']:.3g} "
              f"atom-steps/s); plateau K/N {r['ke_per_particle_plateau']['mean']:.4f}; entropy increase "
              f"{r['entropy_increase_final']['particle']:.3f} (particle), {r['entropy_increase_final']['cell']:.3f} (cell)")
    print(f"-> {args.out}/study.json, {args.out}/fig7.png")
    return 0


def cmd_fields(args) -> int:
    r = fields_workflow(args.run_dir, args.out, grid=args.grid, times=args.times, h=run_h(args.run_dir, args.h))
    print(f"fields on a {args.grid} x {args.grid} grid at t = "
          f"{', '.join(f'{t:g}' for t in r.get('times_used', []))} -> {args.out}/fields.npz, {args.out}/fig6.png")
    return 0


def cmd_entropy(args) -> int:
    r = entropy_workflow(args.run_dir, args.out, h=run_h(args.run_dir, args.h), every=args.every)
    print("entropy increase S(t_end)/Nk - S(0)/Nk: " + ", ".join(
        f"{k} {v:.4f}" for k, v in r["final_delta"].items()) + f" -> {args.out}/entropy.png")
    return 0


def cmd_partition(args) -> int:
    r = partition_workflow(args.run_dir, args.out)
    pl = r["plateau"]
    print(f"plateau over t = {pl['window'][0]:g}..{pl['window'][1]:g}: K/N {pl['ke_per_particle']['mean']:.5f} "
          f"+- {pl['ke_per_particle']['std']:.2g}, Phi/N {pl['pe_per_particle']['mean']:.5f} "
          f"+- {pl['pe_per_particle']['std']:.2g} (mean field 1.5, 0.5) -> {args.out}/partition.png")
    return 0


def cmd_interpenetration(args) -> int:
    r = interpenetration_workflow(args.run_dirs, args.out)
    for label, v in r["runs"].items():
        print(f"{label}: interpenetration {v['interpenetration'][0]:.3f} -> {v['final']:.3f}")
    print(f"-> {args.out}/fig8.png")
    return 0


def _print_spam_column(r, out) -> int:
    fmt = lambda v, f: "n/a" if v is None or v != v else format(v, f)  # noqa: E731
    for n, m in r["runs"].items():
        h = m["hydrostatics"]
        hyd = (f"bulk density vs exact hydrostatics max {fmt(h['max_abs'], '.3g')} (rms {fmt(h['rms'], '.2g')}, "
               f"{h['n_bulk']} particles)" if h["available"] else f"no hydrostatics ({h['why']})")
        frac = ", ".join(f"{fmt(f, '.3f')} at t = {t:g}" for f, t in zip(m["tensile_fraction"], m["stage_times"]))
        clump = ", ".join(fmt(c, ".3f") for c in m["clumped_fraction"])
        print(f"n = {n} ({m['engine']}): {hyd}; tensile area fraction {frac}; clumped fraction (pairs, strings) "
              f"{clump}")
    for c in r["convergence"]:
        print(f"n = {c['sizes'][0]} vs {c['sizes'][1]} at t = {c['time']:g}: tensile overlap "
              f"{fmt(c['tensile_overlap'], '.3f')}, positive {fmt(c['positive_overlap'], '.3f')}")
    print(f"-> {out}/fig10.png, {out}/column.json")
    return 0


def cmd_penetration(args) -> int:
    if args.run_dirs:
        if args.sets or args.quick:
            raise InputError("--set and --quick are for the runs twoview penetration makes itself; with RUN_DIR "
                             "give neither")
        r = penetration_workflow(args.run_dirs, args.out)
        figures = Path(args.out)
    else:
        check_output_dir(args.out)
        scene = load_scene("penetration", (["spacing=1.0"] if args.quick else []) + list(args.sets))
        r = run_and_draw(scene, args.out, progress=not args.quiet)
        figures = Path(args.out) / "figures"
    fmt = lambda v, f: "n/a" if v is None else format(v, f)  # noqa: E731
    for label, run in r["runs"].items():
        m = run["measures"]
        at = "; ".join(f"t = {t:g}: vy {fmt(m.get(f'ball_vy_t{t:g}'), '.3f')}, depth {fmt(m.get(f'depth_t{t:g}'), '.2f')}"
                       for t in (4, 12, 20))
        print(f"{label} (s = {run['spacing']:g}, {fmt(run['wall_seconds'], '.3g')} s): {at}")
    for c in r["comparisons"]:
        print(f"{c['a']} vs {c['b']}: ball vy differs by at most {c['max_vy_difference']:.3g} (t = "
              f"{c['time_max_vy_difference']:g}), depth by {c['max_depth_difference']:.3g}")
    print(f"-> {figures}/fig11.png, {figures}/history.png, {figures}/penetration.json")
    return 0


def cmd_column(args) -> int:
    first = load_scene(str(Path(args.run_dirs[0]) / "scene.toml"))
    if first.builder == "spam-column":
        if args.times is not None:
            raise InputError("--times is for md-column runs; spam-column runs use the release and 10, 20 after it")
        return _print_spam_column(spam_column_workflow(args.run_dirs, args.out), args.out)
    if len(args.run_dirs) != 1:
        raise InputError("md-column takes one run directory")
    r = column_workflow(args.run_dirs[0], args.out, times=args.times)
    hyd = r["hydrostatic_estimate"]
    fmt = lambda v, f: "none" if v is None else format(v, f)  # noqa: E731
    voids, evaporated = r["collapse"]["void_count"], r["collapse"]["evaporated"]
    print(f"equilibrated height {r['equilibrated_height']:g} (cold-lattice hydrostatics "
          f"{fmt(hyd['height'] if hyd else None, '.1f')}; the paper: about 80); lattice sound speed "
          f"{r['lattice_sound_speed']:.3f} (the paper: about 9); front speed {fmt(r['front_speed'], '.3g')}; "
          f"voids at the end {voids[-1] if voids else 'none'}, evaporated {evaporated[-1] if evaporated else 'none'} "
          f"-> {args.out}/fig9.png")
    return 0


COMMANDS = {"scenes": cmd_scenes, "show": cmd_show, "deck": cmd_deck, "run": cmd_run, "collect": cmd_collect,
            "check": cmd_check, "resume": cmd_resume,
            "compare": cmd_compare, "study": cmd_study, "validate": cmd_validate, "fields": cmd_fields,
            "entropy": cmd_entropy, "partition": cmd_partition, "interpenetration": cmd_interpenetration, "column": cmd_column,
            "penetration": cmd_penetration}


class Terminated(KeyboardInterrupt):
    """SIGTERM (what batch schedulers send), handled like Ctrl-C: the run stops and its staging is removed."""


def _on_sigterm(signum, frame):
    raise Terminated()


# The policy notes of this command, printed once each when it ends: a command refused as bad input (exit 2) ran
# nothing, so what a policy would have changed is not news, and its one line stays the error alone.
_PENDING_NOTES: list[str] = []


def _show_warning(show, message, category, filename, lineno, file=None, line=None):
    """twoview's warnings as the CLI's one-line notes and warnings on stderr; others as Python shows them."""
    if issubclass(category, PolicyWarning):
        _notes([str(message)])
    elif issubclass(category, TwoviewWarning):
        print(f"twoview: warning: {message}", file=sys.stderr)
    else:
        show(message, category, filename, lineno, file, line)


def _flush_notes() -> None:
    for note in _PENDING_NOTES:
        print(f"twoview: note: {note}", file=sys.stderr)
    _PENDING_NOTES.clear()


def main(argv=None) -> int:
    """The console entry point.  While the command runs, SIGTERM stops it as Ctrl-C does and twoview's warnings
    are stderr lines; the previous SIGTERM handler and warning display are restored on every return."""
    args = build_parser().parse_args(argv)
    _PENDING_NOTES.clear()
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.getsignal(signal.SIGTERM)
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = functools.partial(_show_warning, warnings.showwarning)
            code = _run_command(args)
        if code == 2:
            _PENDING_NOTES.clear()
        _flush_notes()
        return code
    finally:
        if previous is not None:  # None: a handler not set from Python, which cannot be put back from Python
            signal.signal(signal.SIGTERM, previous)


def _run_command(args) -> int:
    """One command, with the CLI's one-line messages and exit codes for its errors and interruptions."""
    try:
        return COMMANDS[args.command](args)
    except TwoviewError as err:
        print(f"twoview: error: {err}", file=sys.stderr)
        return err.exit_code
    except (OSError, MemoryError) as err:  # a full disk, a file that vanished, memory the estimate missed
        where = f": {err.filename}" if getattr(err, "filename", None) else ""
        what = err.strerror if isinstance(err, OSError) and err.strerror else (str(err) or type(err).__name__)
        print(f"twoview: error: {what}{where}; nothing was written under the output name", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        cause = err.__context__ if isinstance(err, Resumable) else err
        what = "terminated (SIGTERM)" if isinstance(cause, Terminated) else "interrupted"
        if isinstance(err, Resumable):
            print(f"twoview: {what}; continue the run with: twoview resume {err.out}", file=sys.stderr)
        else:
            print(f"twoview: {what}; nothing was written under the output name", file=sys.stderr)
        return 143 if isinstance(cause, Terminated) else 130


if __name__ == "__main__":
    sys.exit(main())
