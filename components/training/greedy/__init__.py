"""The greedy check of the training loop: the TorchRL reference and its fast twin on plain tensors."""
