"""planning_core.schedule."""
