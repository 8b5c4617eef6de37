"""planning_core.structure."""
