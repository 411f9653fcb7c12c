"""What the transforms share: their base classes and helpers (``common.py``), the numba kernels of
the CPU path (``observations_numba.py``, ``coverage_numba.py``, ``shaping_numba.py``) and the
vectorised torch ops of other devices (``observations_torch.py``), tested to agree."""
