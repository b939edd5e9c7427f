"""Verification cases of the smooth-particle solid, each with its exact answer (the PySPH pattern).

A free square block, |x|, |y| <= size/2, of the penetration scene's material on the same square lattice,
started at zero stress with a velocity field (``case``):

* ``p-wave``: v_x = A exp(-(x/w)^2).  With zero initial strain the bump splits into two halves travelling
  at +-c_p = sqrt((K + 4G/3)/rho) (plane strain, uniaxial: the exact linear elastic solution
  v = [f(x - c t) + f(x + c t)] / 2) until the release from the free edges |y| = size/2 reaches the centre.
* ``s-wave``: v_y = A exp(-(x/w)^2): two shear pulses at +-c_s = sqrt(G/rho).
* ``uniaxial``: v_x = rate x, the Lagrangian velocity field of uniaxial strain (stretch 1 + rate t,
  D_xx = rate / (1 + rate t)); the centre stays in uniaxial strain until the release from the free edges
  arrives (size/2 / c_p).  Exact (twoview.physics.solid_theory): sigma_xx = (K + 4G/3) eps with
  eps = ln(1 + rate t) until 2G |eps| = Y, then K eps + (2/3) Y sign(eps), the von Mises stress Y.

A = 0.01 (strain A / c ~ 2e-3, a tenth of the yield strain Y/2G = 0.026: linear, elastic), w = 4
spacings, rate = -0.02 (compression; yield at t = 1.3).  The measurements (twoview.analysis.penetration):
the pulse's speed along the centre band |y| < 5, fitted from when the two halves have separated (peak
beyond 2 w) until the release from the free edges reaches the band ((size/2 - 5) / c_p = 4.3); the stress of
the centre particles |x|, |y| < 2.  The discretisation slows the pulses by O((h/w)^2): at spacing 1 (h/w =
0.5) by 3.1 % (P) and 4.4 % (S), at 0.5 by 1.0 % and 1.3 %.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.penetration import uniaxial_history, wave_front
from ..errors import InputError
from ..physics.solid_theory import uniaxial_strain_stress, wave_speeds
from ..scene.builder import Analysis, Built, SceneBuilder
from ..scene.model import Box, Particles
from ..scene.params import Param
from .penetration import SOLID_PARAMETERS, meta_of, solid_of, square_lattice

BAND, REGION = 5.0, 2.0


class SolidBlockBuilder(SceneBuilder):
    name = "solid-block"
    description = ("verification of the smooth-particle solid: elastic wave speeds and the elastic limit under "
                   "uniaxial strain, against their exact values")
    parameters = {
        "case": Param(str, "the verification case", choices=("p-wave", "s-wave", "uniaxial")),
        "size": Param(float, "side of the square block", gt=0),
        **SOLID_PARAMETERS,
        "amplitude": Param(float, "velocity amplitude A of the pulse (p-wave, s-wave)", gt=0),
        "width": Param(float, "width w of the Gaussian pulse exp(-(x/w)^2)", gt=0),
        "rate": Param(float, "strain rate of the uniaxial case (negative: compression)", check=lambda v: None if v
                      else "rate must not be 0"),
    }
    observables_doc = {
        "wave_speed": "speed of the right-going pulse along the centre band |y| < 5, fitted from when the two "
                      "pulses have separated (peak beyond 2 w) until the release from the free edges reaches the "
                      "band ((size/2 - 5) / c_p) (waves)",
        "wave_speed_stderr": "its standard error",
        "wave_speed_exact": "c_p or c_s of the material (theory, for the record)",
        "uniaxial_modulus": "least-squares slope d sigma_xx / d eps of the centre before yield (uniaxial; exact "
                            "K + 4G/3)",
        "yield_equivalent_stress": "mean von Mises stress of the centre after yield (exact: Y)",
        "yield_sxx": "sigma_xx of the centre at the first frame on the yield surface",
        "yield_sxx_error": "(yield_sxx - exact) / |exact|, the exact value K eps + (2/3) Y sign eps at that frame's time",
        "uniaxial_sxx_final": "sigma_xx of the centre at the end",
        "uniaxial_sxx_final_exact": "the exact value at the end (the hourglass control's viscous form, acting on "
                                    "roundoff-level hourglass errors in plastic flow, moves the measured value by "
                                    "~1 % at t = 4; with hourglass = 0 it agrees to 1e-5)",
        "yield_onset_strain": "|eps| of the first frame with plastic strain (exact: Y / 2G, within one frame)",
    }

    def derived_parameters(self, params: dict) -> dict:
        cp, cs = wave_speeds(params["youngs"], params["poisson"], params["density"])
        g = params["youngs"] / (2 * (1 + params["poisson"]))
        return {"p_wave_speed": cp, "shear_wave_speed": cs, "yield_strain": params["yield_stress"] / (2 * g)}

    def size_estimate(self, params: dict) -> tuple[float, float]:
        """(size / s)^2 particles, pi (h/s)^2 neighbours each."""
        return (params["size"] / params["spacing"]) ** 2, math.pi * params["h_over_spacing"] ** 2

    def build(self, params: dict) -> Built:
        half, s = 0.5 * params["size"], params["spacing"]
        if half < 4 * params["width"]:
            raise InputError(f"size = {params['size']:g} is too small for a pulse of width {params['width']:g}: the "
                             "block must be at least 8 widths across")
        x = square_lattice(-half, half, -half, half, s)
        v = np.zeros_like(x)
        bump = params["amplitude"] * np.exp(-(x[:, 0] / params["width"]) ** 2)
        if params["case"] == "p-wave":
            v[:, 0] = bump
        elif params["case"] == "s-wave":
            v[:, 1] = bump
        else:
            v[:, 0] = params["rate"] * x[:, 0]
        margin = 2.0 * params["h_over_spacing"] * s
        box = Box(lo=(-half - margin, -half - margin), hi=(half + margin, half + margin), periodic=(False, False))
        return Built(box=box, particles=Particles.create(x, v, params["density"] * s * s),
                     interactions=(solid_of(params),))

    def default_dt(self, params: dict) -> float:
        return 0.01 * params["spacing"]

    def default_time(self, params: dict) -> float:
        return 4.0

    def analyses(self) -> tuple[Analysis, ...]:
        return (Analysis("solid-block", block_observables, "wave speeds or the uniaxial stress history of the "
                         "centre (twoview.analysis.penetration)"),)


def block_observables(scene, run_dir) -> dict:
    p = scene.parameters
    cp, cs = wave_speeds(p["youngs"], p["poisson"], p["density"])
    if p["case"] in ("p-wave", "s-wave"):
        comp = "x" if p["case"] == "p-wave" else "y"
        fit = wave_front(run_dir, comp, band=BAND, c_p=cp, meta=meta_of(scene))
        out = {"wave_speed": fit["c"], "wave_speed_stderr": fit["c_err"], "wave_speed_exact": cp if comp == "x" else cs}
        return {k: (float(v) if math.isfinite(v) else None) for k, v in out.items()}  # no fit (too short a run): null
    h = uniaxial_history(run_dir, region=REGION, meta=meta_of(scene))
    t, sxx, seq, ep = (np.asarray(h[k]) for k in ("time", "sxx", "seq", "ep"))
    eps = np.log1p(p["rate"] * t)
    elastic, plastic = (ep <= 0) & (t > 0), ep > 0
    out = {}
    if elastic.sum() >= 2:
        out["uniaxial_modulus"] = float(np.sum(sxx[elastic] * eps[elastic]) / np.sum(eps[elastic] ** 2))
    if plastic.any():
        out["yield_equivalent_stress"] = float(np.mean(seq[plastic]))
        out["yield_onset_strain"] = float(abs(eps[np.argmax(plastic)]))
    exact = uniaxial_strain_stress(np.array([t[-1]]), p["rate"], p["youngs"], p["poisson"], p["yield_stress"])
    out["uniaxial_sxx_final"] = float(sxx[-1])
    out["uniaxial_sxx_final_exact"] = float(np.asarray(exact["sxx"])[0])
    if plastic.any():
        k = int(np.argmax(plastic))  # the first frame on the yield surface
        at = uniaxial_strain_stress(np.array([t[k]]), p["rate"], p["youngs"], p["poisson"], p["yield_stress"])
        out["yield_sxx"] = float(sxx[k])
        exact_k = float(at["sxx"][0])
        out["yield_sxx_error"] = float((sxx[k] - exact_k) / abs(exact_k)) if exact_k else None
    return {k: (v if v is not None and math.isfinite(v) else None) for k, v in out.items()}


BUILDER = SolidBlockBuilder()
