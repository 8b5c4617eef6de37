"""Task level: arm assignment for a fixed removal order (paper §IV-C)."""
