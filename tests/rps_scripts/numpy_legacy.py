"""A legacy line of the classic examples: np.mat, removed in NumPy 2, parses a matrix."""

import numpy as np

print("np.mat:", np.array(np.mat("1 0.5; -0.5 0")).tolist())  # noqa: NPY201
