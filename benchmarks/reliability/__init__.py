"""Faults, memory and resume costs."""
