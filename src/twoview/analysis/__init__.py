"""Analysis: functions take trajectories or fields and return plain data and arrays; they never import engines."""
