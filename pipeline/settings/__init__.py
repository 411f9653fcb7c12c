"""The config layer: a composed Hydra config in, checked and typed settings out (``load.py``).

Every check of a config happens here, once, before any work starts; the tasks receive
:class:`~pipeline.settings.load.Settings` and never read the ``DictConfig``. One module a
section: ``env``, ``learning`` (variant, algo, shaping), ``train``, ``evaluate`` (``eval``,
``plan``, ``watch``), ``planners`` (the registry), ``tracking``, ``study``; ``resume`` finds a
resumed run's checkpoint; ``params`` is what a run shows in MLflow; ``command_line`` checks
the arguments before Hydra composes them; ``errors`` holds ``ConfigError`` and the value checks.
"""
