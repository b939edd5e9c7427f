"""The LAMMPS engine: write the deck (pure text), execute it (Python API or mpiexec), read what it wrote."""
