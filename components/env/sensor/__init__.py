"""The range sensor of ``CleaningEnv`` (``sensor_radius``): its rays, kernels and known map.

``rays`` holds the geometry (built once per radius and metric), ``kernel_numba`` and
``kernel_torch`` the per-step update of the known map, ``known_map`` the definitions a
planner or a test reads the known map with. ``docs/sensor.md`` describes it all.
"""

from components.env.sensor.rays import SENSOR_METRICS, SensorRays, ray_cells

__all__ = ["SENSOR_METRICS", "SensorRays", "ray_cells"]
