"""twoview: Hoover's particle problems as scenes, run on two engines and compared.

Scenes come from W. G. Hoover, "Computational Physics with Particles -
Nonequilibrium Molecular Dynamics and Smooth Particle Applied Mechanics" (2007).
Each scene runs on LAMMPS (through its Python API or ``mpiexec``) and on an
in-house NumPy reference integrator; both write the same run directory format.
"""

__version__ = "0.1.0"
