"""planning_core.samples."""
