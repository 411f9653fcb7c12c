"""Experiment tracking: MLflow runs that resume, deduplicate and compare cleanly."""
