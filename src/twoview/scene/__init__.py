"""Scenes: frozen descriptions of a simulation, validated where they come in."""

from .model import Box, HarmonicBonds, Outputs, PairPotential, Particles, RunControl, Scene

__all__ = ["Box", "HarmonicBonds", "Outputs", "PairPotential", "Particles", "RunControl", "Scene"]
