"""The in-house NumPy reference engine: force functions built from a scene, and steppers."""
