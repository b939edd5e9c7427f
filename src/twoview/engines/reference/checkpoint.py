"""Checkpoints of the reference engine: everything its time loop carries from one step to the next.

A checkpoint holds the state (x, v, rho, e), the rates at it (the next step reuses them: for smooth
particles they were evaluated at the extrapolated velocity, so they cannot be recomputed from the state),
the energy watch (E0, its scale, the thermostat's work), the force-evaluation count, whether the lateral
release has happened, the sizes of thermo.csv and traj.dump at that step, and the Verlet lists of the pair
terms (a list built afresh holds the same pairs within the cutoff, but other candidates beyond it, and so
other block sums of the potential energy in the last bit).  Resuming from it repeats the uninterrupted
run bit for bit.  It is written to a temporary file and renamed, so a kill leaves the
previous checkpoint or the new one, never half of one; the record that commits it (twoview.checkpoint_record:
its sha256, the run's inputs and the outputs up to it) is written before the rename and renamed after it, and
a resume believes the checkpoint only where the record matches it.
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...checkpoint_record import PrefixHashes, commit, make_record, write_pending
from ...errors import ReadError
from .terms import Rates, State

NAME = "checkpoint.npz"
STATE_FIELDS = ("x", "v", "rho", "e")
RATE_FIELDS = ("force", "xdot", "rhodot", "rho", "edot")


@dataclass
class Checkpoint:
    step: int
    state: State
    rates: Rates
    watch: dict  # e0, scale, work, evaluations, released, isolated_max, thermo_bytes, dump_bytes
    lists: dict = field(default_factory=dict)  # term index -> Verlet list arrays (LIST_FIELDS)

    def save(self, folder: Path, hashes: PrefixHashes | None = None) -> None:
        """Write checkpoint.npz and the record that commits it (twoview.checkpoint_record): the new data and
        record are complete on disk before either replaces the old one."""
        arrays = {f"s_{k}": getattr(self.state, k) for k in STATE_FIELDS if getattr(self.state, k) is not None}
        arrays |= {f"l{t}_{k}": v for t, rec in self.lists.items() for k, v in rec.items()}
        arrays |= {f"r_{k}": getattr(self.rates, k) for k in RATE_FIELDS if getattr(self.rates, k) is not None}
        tmp = Path(folder) / f".{NAME}.tmp"
        with open(tmp, "wb") as fh:
            np.savez(fh, step=np.int64(self.step), r_pe=np.float64(self.rates.pe),
                     watch_keys=np.array(list(self.watch)), watch_values=np.array([float(v) for v in
                                                                                  self.watch.values()]), **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        sizes = {"thermo.csv": int(self.watch["thermo_bytes"]), "traj.dump": int(self.watch["dump_bytes"])}
        record = make_record(folder, engine="reference", step=self.step, data_file=NAME, data_path=tmp,
                             output_bytes=sizes, hashes=hashes or PrefixHashes())
        write_pending(folder, record)
        os.replace(tmp, Path(folder) / NAME)
        commit(folder)


def load(folder: Path) -> Checkpoint:
    path = Path(folder) / NAME
    try:
        with np.load(path) as z:
            get = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise ReadError(f"{path} cannot be read: {err}") from None
    state = State(*(get.get(f"s_{k}") for k in STATE_FIELDS))
    rates = Rates(force=get["r_force"], pe=float(get["r_pe"]),
                  **{k: get.get(f"r_{k}") for k in RATE_FIELDS if k != "force"})
    watch = dict(zip((str(k) for k in get["watch_keys"]), (float(v) for v in get["watch_values"])))
    lists: dict = {}
    for key, v in get.items():
        if key.startswith("l") and "_" in key and key[1:key.index("_")].isdigit():
            lists.setdefault(int(key[1:key.index("_")]), {})[key[key.index("_") + 1:]] = v
    return Checkpoint(int(get["step"]), state, rates, watch, lists)


def consistency_problem(folder: Path, scene, step: int) -> str | None:
    """What makes checkpoint.npz unfit to continue ``scene`` from ``step`` (None: nothing): its step, the shapes
    of its state against the scene's particles, non-finite values."""
    try:
        c = load(folder)
    except (ReadError, KeyError, ValueError, TypeError) as err:
        return f"{NAME} cannot be read: {err}"
    n, d = scene.particles.n, scene.dimension
    if c.step != step:
        return f"{NAME} holds step {c.step}, its record step {step}"
    for name in ("x", "v"):
        a = getattr(c.state, name)
        if a is None or a.shape != (n, d):
            return (f"{NAME} holds {name} of shape {None if a is None else a.shape}, the scene {n} particles in "
                    f"{d} dimensions")
    for name in STATE_FIELDS:
        a = getattr(c.state, name)
        if a is not None and not np.all(np.isfinite(a)):
            return f"{NAME} holds non-finite values of {name}"
    if c.rates.force is None or c.rates.force.shape != (n, d):
        return f"{NAME} holds no forces for the scene's {n} particles"
    return None


def list_state(nl) -> dict | None:
    """The arrays of a VerletList that make its next sums the same (None before its first build)."""
    if nl.x_built is None:
        return None
    return {"i": nl.i, "j": nl.j, "shift": nl.shift, "x_built": nl.x_built, "builds": np.int64(nl.builds)}


def restore_list(nl, rec: dict) -> None:
    """Give a VerletList (NumPy or compiled) the arrays of list_state: the pairs are the same either way, so a
    checkpoint written with one kind of kernels resumes with the other."""
    nl.restore(rec["i"], rec["j"], rec["shift"], rec["x_built"], rec["builds"])
