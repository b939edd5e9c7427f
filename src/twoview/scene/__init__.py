"""Scenes: frozen descriptions of a simulation, validated where they come in, and the builder protocol."""

from .builder import Analysis, Built, SceneBuilder, ValidationReport
from .model import Box, HarmonicBonds, LammpsOptions, Outputs, PairPotential, Particles, RunControl, Scene

__all__ = ["Analysis", "Box", "Built", "HarmonicBonds", "LammpsOptions", "Outputs", "PairPotential", "Particles",
           "RunControl", "Scene", "SceneBuilder", "ValidationReport"]
