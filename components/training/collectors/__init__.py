"""Parallel collection: TorchRL's multi-process and Ray collectors around the training loop."""
