"""planning_core.assembly."""
