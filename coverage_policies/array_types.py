"""The array type aliases of the coverage layer and the application (which imports them from
here); the testbed (``robotarium_sim``) does not import the coverage layer and annotates with
``numpy.ndarray``."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Float64 arrays: positions ``(N, 2)``, weights ``(N,)``, trajectories ``(T+1, N, 2)``.
FloatArray = NDArray[np.float64]

#: Index arrays: owners, labels, row indices.
IntArray = NDArray[np.intp]
