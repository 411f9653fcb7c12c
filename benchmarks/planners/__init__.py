"""Planner and learned-policy quality on the suites."""
