"""planning_core.cell."""
