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

import math
from dataclasses import dataclass
from typing import Callable

from . import chain, column, heat_conduction, lucy_fluid, solid_theory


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


def _heat_rates(c: dict) -> tuple[float, float, float]:
    """(k h, continuum rate, lattice rate) of a heat-conduction run's context (L = nx, spacing 1)."""
    k = 2.0 * math.pi * c["mode"] / c["nx"]
    args = (c["conductivity"], c["rho0"], c["heat_capacity"])
    return k * c["h"], heat_conduction.continuum_rate(c["form"], k, *args), \
        heat_conduction.lattice_rate(c["form"], k, c["h"], *args)


def _heat_discrete(c: dict) -> float:
    return heat_conduction.observed_rate(c["integrator"], _heat_rates(c)[2], c["dt"])


HEAT_NEXT_ORDERS = 0.1  # the allowance's margin for the (kh)^4 terms and the lattice's fourth moment


def _heat_continuum(c: dict) -> tuple[float, float]:
    kh, exact, _ = _heat_rates(c)
    expected = heat_conduction.observed_rate(c["integrator"], exact, c["dt"])
    m = heat_conduction.lattice_factor(c["form"], c["h"])
    bound = m * heat_conduction.SMOOTHING_COEFFICIENT[c["form"]] * kh * kh + abs(m - 1.0)
    return expected, (1.0 + HEAT_NEXT_ORDERS) * bound * expected


def _solid(key: str) -> Callable[[dict], float]:
    """Exact elastic and elastic-plastic values of a solid's parameters (physics.solid_theory)."""
    def f(c: dict) -> float:
        e, nu, rho, y = c["youngs"], c["poisson"], c["density"], c["yield_stress"]
        k = solid_theory.elastic_constants(e, nu)
        if key == "p_wave_speed":
            return solid_theory.wave_speeds(e, nu, rho)[0]
        if key == "s_wave_speed":
            return solid_theory.wave_speeds(e, nu, rho)[1]
        if key == "m_modulus":
            return k["m_modulus"]
        if key == "yield_strain":
            return y / (2.0 * k["shear"])
        if key == "sxx_final":
            return float(solid_theory.uniaxial_strain_stress([c["time"]], c["rate"], e, nu, y)["sxx"][0])
        return y
    return f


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
    "heat_conduction_discrete_rate": Theory(_heat_discrete, "decay rate of a sinusoid in smooth particles at rest on "
                                            "a square lattice: the exact lattice-sum rate, through the integrator's "
                                            "exact factor per step (physics.heat_conduction)"),
    "heat_conduction_continuum_rate": Theory(_heat_continuum, "the continuum decay rate D k^2 or kappa k^2/(rho c) "
                                             "through the integrator's factor per step, with the allowance "
                                             "1.1 (M2^p C (kh)^2 + |M2^p - 1|) of the discretisation "
                                             "(physics.heat_conduction)", gives_allowance=True),
    "solid_p_wave_speed": Theory(_solid("p_wave_speed"), "P-wave speed sqrt((K + 4G/3)/rho) of linear elasticity "
                                 "in plane strain (physics.solid_theory)"),
    "solid_s_wave_speed": Theory(_solid("s_wave_speed"), "shear-wave speed sqrt(G/rho) (physics.solid_theory)"),
    "solid_uniaxial_modulus": Theory(_solid("m_modulus"), "the uniaxial-strain modulus K + 4G/3: d sigma_xx / d eps "
                                     "of linear elasticity with eps_yy = eps_zz = 0 (physics.solid_theory)"),
    "solid_yield_stress": Theory(_solid("yield_stress"), "von Mises: on the yield surface the equivalent stress "
                                 "sqrt(3/2) |dev sigma| equals Y (perfect plasticity, no hardening)"),
    "solid_yield_strain": Theory(_solid("yield_strain"), "uniaxial strain reaches the yield surface at |eps| = "
                                 "Y / 2G (sqrt(3/2)|2G dev eps| = 2G |eps|; physics.solid_theory)"),
    "solid_uniaxial_sxx_final": Theory(_solid("sxx_final"), "sigma_xx of hypoelastic perfect plasticity under "
                                       "uniaxial strain at the run's end: K eps + (2/3) Y sign eps, eps = ln(1 + "
                                       "rate t) (physics.solid_theory)"),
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
