"""planning_core.sequence."""
