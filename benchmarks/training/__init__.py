"""Training speed and the peers side by side."""
