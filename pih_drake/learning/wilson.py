"""Wilson score representation (paper section 3.2, equations 2-4).

Neighbourhood independent: each grid point's estimate uses only the outcomes at that point.
"""

from __future__ import annotations

import numpy as np

from pih_drake.learning.base import Representation
from pih_drake.learning.binomial import wilson_interval


class WilsonRepresentation(Representation):
    """Wilson score mean and interval per grid point (eqs. 3, 4).

    Args:
        z: normal quantile of the interval (default 1.96, a 95 % interval).
    """

    kind = "wilson"

    def _compute(self) -> tuple[np.ndarray, np.ndarray]:
        return wilson_interval(self.n, self.s, self.z)
