"""Evaluation: run planners and policies through the env, summarize, report (results.json, table, pictures)."""
