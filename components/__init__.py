"""Components: the cleaning env, its transforms, planners, training and tracking.

Importing this package before torch sets ``OMP_WAIT_POLICY=PASSIVE`` (unless set): torch
and the numba kernels share one OpenMP runtime, and with its default busy-waiting the
threads idling after a numba parallel region starve torch's next op. Measured on 2 cores:
a PPO run to solve empty5x5 took 26 s spinning and 2.5 s passive.
"""

import os
import sys
import warnings

if "OMP_WAIT_POLICY" not in os.environ:
    if "torch" in sys.modules:
        warnings.warn("components was imported after torch with OMP_WAIT_POLICY unset: the env and its "
                      "transforms may run up to 20x slower. Import components first, or set "
                      "OMP_WAIT_POLICY=PASSIVE in the environment.", RuntimeWarning, stacklevel=2)
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
