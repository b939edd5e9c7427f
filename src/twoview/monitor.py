"""Progress display and the stability watch shared by both engines."""

from __future__ import annotations

import math
import sys
import time

# A run is declared unstable when |E - E0| exceeds this fraction of the energy scale.
ENERGY_JUMP_BOUND = 1.0
# A run that stays below the bound but whose energy drifted beyond this fraction is ok with a warning.
ENERGY_WARNING_LEVEL = 0.01


class Progress:
    """One status line on stderr: ``label  step 500/10240 (5%)  1.2 s``.

    On a terminal it redraws in place; otherwise it prints the final line, and a
    line every 10% once the run has taken more than 2 s.
    """

    def __init__(self, label: str, total: int, enabled: bool = True, stream=None):
        self.label, self.total, self.enabled = label, max(int(total), 1), enabled
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self.last_print = self.last_decile = -math.inf  # nothing printed yet
        self.final_printed = False

    def update(self, step: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter() - self.t0
        frac = min(step / self.total, 1.0)
        text = f"{self.label}  step {step}/{self.total} ({100 * frac:3.0f}%)  {now:.1f} s"
        if self.tty:
            if now - self.last_print >= 0.2 or step >= self.total:
                self.stream.write("\r" + text)
                self.stream.flush()
                self.last_print = now
        else:
            # Not a terminal (a log): the final line always, tenths only once a run has taken a while.
            decile = int(10 * frac)
            if self.final_printed:
                return  # the final line once, however often an engine reports the last step
            if step >= self.total or (decile > self.last_decile and now > 2.0):
                self.stream.write(text + "\n")
                self.stream.flush()
                self.last_decile = decile
                self.final_printed = step >= self.total

    def done(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _clock(s: float) -> str:
    if s < 60:
        return f"{s:.1f} s"
    m, sec = divmod(s, 60)
    return f"{int(m)} min {sec:02.0f} s" if m < 60 else f"{int(m // 60)} h {int(m % 60):02d} min"


class Overall:
    """A line before each item of a long command (a validation's runs):
    ``validate chain [####------] run 4 of 12: reference-rk4; 3.2 s elapsed, about 6.1 s left``.

    ``weights``: each item's expected cost (e.g. particles x steps x force evaluations a step); the time left is
    the time elapsed times the weight still to run over the weight done."""

    def __init__(self, label: str, weights, enabled: bool = True, stream=None):
        self.label, self.weights = label, [max(float(w), 0.0) for w in weights]
        self.enabled, self.stream = enabled and len(self.weights) > 1, stream or sys.stderr
        self.t0 = time.perf_counter()

    def start(self, k: int, name: str) -> None:
        """Item ``k`` (from 0) named ``name`` starts."""
        if not self.enabled:
            return
        n, elapsed = len(self.weights), time.perf_counter() - self.t0
        done, left = sum(self.weights[:k]), sum(self.weights[k:])
        filled = round(10 * done / (done + left)) if done + left > 0 else 0
        when = (f"{_clock(elapsed)} elapsed, about {_clock(elapsed * left / done)} left" if k and done > 0
                else "the time left is known after the first run")
        self.stream.write(f"{self.label} [{'#' * filled}{'-' * (10 - filled)}] run {k + 1} of {n}: {name}; {when}\n")
        self.stream.flush()


def energy_scale(e0: float, ke0: float, pe0: float) -> float:
    """The scale energy jumps are measured against: max(|E0|, |K0| + |Phi0|), or 1 if all vanish."""
    s = max(abs(e0), abs(ke0) + abs(pe0))
    return s if s > 0 else 1.0


def check_energy(step: int, etotal: float, e0: float, scale: float, dt: float) -> str | None:
    """Return a message if the energy is non-finite or has jumped beyond the bound, else None."""
    if not math.isfinite(etotal):
        return (f"the total energy became non-finite at step {step}: the integration is unstable; "
                f"try a smaller dt (now {dt:g})")
    jump = abs(relative_energy_error(etotal, e0, scale))
    if jump > ENERGY_JUMP_BOUND:
        return (f"the total energy changed by {jump:.3g} of its scale by step {step} (bound {ENERGY_JUMP_BOUND:g}): "
                f"the integration is unstable; try a smaller dt (now {dt:g})")
    return None


def relative_energy_error(etotal, e0: float, scale: float):
    """(E - E0) / scale: the relative energy error of every report and watch (scale from :func:`energy_scale`)."""
    return (etotal - e0) / scale


def first_bad_row(thermo: dict, dt: float) -> str | None:
    """The message for the first thermo row that is non-finite or beyond the energy bound (None: all fine)."""
    if len(thermo["etotal"]) == 0:
        return None
    e0 = float(thermo["etotal"][0])
    scale = energy_scale(e0, thermo["ke"][0], thermo["pe"][0])
    for step, e in zip(thermo["step"], thermo["etotal"]):
        bad = check_energy(int(step), float(e), e0, scale, dt)
        if bad:
            return bad
    return None


def energy_warning(thermo: dict, from_step: int = 0) -> str | None:
    """A warning when max |E - E_ref| over the rows from ``from_step`` on (E_ref: the first of them; before it a
    thermostat acts) exceeds ENERGY_WARNING_LEVEL of the energy scale, else None."""
    sel = thermo["step"] >= from_step
    e, ke, pe = thermo["etotal"][sel], thermo["ke"][sel], thermo["pe"][sel]
    if len(e) < 2:
        return None
    rel = relative_energy_error(e, e[0], energy_scale(e[0], ke[0], pe[0]))
    worst = float(max(abs(rel.max()), abs(rel.min())))
    if not worst > ENERGY_WARNING_LEVEL:
        return None
    where = f" after step {from_step} (the kinetic-energy control acts before it)" if from_step else ""
    return (f"the total energy drifted by up to {worst:.3g} of its scale{where}, beyond the warning level "
            f"{ENERGY_WARNING_LEVEL:g}: the results carry that much integration error; a smaller dt reduces it")

