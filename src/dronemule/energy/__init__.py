"""Energy: the radio / UAV / cost model (``model``), the optimal range r* (``rangeopt``) and
the upload-time checks of assumption A1 (``upload``).

``from dronemule.energy import RadioParams, uav_energy, ...`` gives the names of ``model``.
"""

from .model import *  # noqa: F401,F403
from .model import __all__  # noqa: F401
