"""The command line and the tasks it runs (train, evaluate, study), configured by Hydra."""

import components  # noqa: F401  (first: sets the OpenMP wait policy before torch loads)
