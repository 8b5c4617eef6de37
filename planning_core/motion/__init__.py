"""planning_core.motion."""
