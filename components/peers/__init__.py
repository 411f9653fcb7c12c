"""Adapters that let other RL libraries train on this project's envs (optional extra ``peers``)."""
