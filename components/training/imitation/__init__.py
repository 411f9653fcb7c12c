"""Warm starts from a planner's paths: behaviour cloning and DAgger."""
