"""Named theory functions: the expected values a validation case may name instead of a number.

A check in ``validation/*.toml`` writes ``theory = "NAME"``; the validation
runner calls ``evaluate(NAME, context)`` with the context of each measured
item (the scene's parameters, the run's dt and steps, and whatever the
measurement adds) and compares the value with the theory's result.  A theory
returns the expected number, or ``(expected, allowance)`` where the allowance
is an uncertainty of the theory itself (e.g. a sampling shortfall) that is
added to the check's tolerance.  Each entry only adapts the context to a
physics function defined elsewhere in this package.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import chain, column, lucy_fluid


class NotApplicable(ValueError):
    """The theory (or a measurement) does not apply to this item; the check is reported as not applicable."""


def _chain_rk4(c: dict) -> float:
    return chain.rk4_final_rel_error(c["n"], c["mode"], c["amplitude"], c["spring"], c["mass"], c["dt"], c["steps"])


def _chain_verlet(c: dict) -> tuple[float, float]:
    if c["mode"] == "all":
        raise NotApplicable("the (w dt)^2/4 bound holds for a chain started in a single mode")
    return chain.verlet_max_rel_error(c["n"], c["mode"], c["spring"], c["mass"], c["dt"], c["steps"])


def _rpa(key: str) -> Callable[[dict], float]:
    def f(c: dict) -> float:
        return lucy_fluid.expanded_rpa_partition(c["rho0"], c["energy_per_particle"], c["h"])[key]
    return f


def _hydrostatic_height(c: dict) -> float:
    return column.hydrostatic_height(c["n"] / c["width"], c["g"])["height"]


@dataclass(frozen=True)
class Theory:
    function: Callable[[dict], float | tuple[float, float]]
    doc: str
    gives_allowance: bool = False  # returns (expected, allowance)


THEORIES: dict[str, Theory] = {
    "chain_rk4_final_rel_error": Theory(_chain_rk4, "exact RK4 energy error of the harmonic chain: each normal "
                                        "mode's energy times |R(i w dt)|^(2 steps) (physics.chain, linear_theory)"),
    "chain_verlet_max_rel_error": Theory(_chain_verlet, "largest velocity-Verlet energy error of a single chain "
                                         "mode, (w dt)^2/4 from the shadow energy, with its sampling allowance",
                                         gives_allowance=True),
    "rpa_ke_per_particle": Theory(_rpa("ke_per_particle"), "K/N of the 2D Lucy fluid at rho0/4 and E/N in the "
                                  "random-phase approximation (physics.lucy_fluid)"),
    "rpa_pe_per_particle": Theory(_rpa("pe_per_particle"), "Phi/N of the 2D Lucy fluid at rho0/4 and E/N in the "
                                  "random-phase approximation (physics.lucy_fluid)"),
    "hydrostatic_height": Theory(_hydrostatic_height, "height of a cold triangular-lattice column of n/width "
                                 "particles per unit width in gravity g (physics.column)"),
}


def evaluate(name: str, context: dict) -> tuple[float, float]:
    """(expected, allowance) of theory ``name`` for ``context``.

    KeyError for an unknown name; a context that lacks an input of the theory raises ValueError naming it."""
    theory = THEORIES[name]
    try:
        out = theory.function(context)
    except KeyError as err:
        raise ValueError(f"theory {name} needs {err.args[0]!r}, which the measured item does not provide "
                         f"(it provides {', '.join(sorted(context))})") from None
    if isinstance(out, tuple):
        return float(out[0]), float(out[1])
    return float(out), 0.0
