"""Env speed: steps per second through TorchRL, collection options."""
