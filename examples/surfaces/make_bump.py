"""Write bump.npy: a 0.4 m x 0.4 m table at z = 0.25 m with a 2 cm Gaussian bump.

The grid's spacing is 2 cm (21 x 21 points from (0.15, -0.2)); the bump's centre is at
(0.35, 0.0), its width 4 cm. Run: ``python examples/surfaces/make_bump.py``.
"""

from pathlib import Path

import numpy as np

CELL, ORIGIN, N = 0.02, (0.15, -0.2), 21


def bump() -> np.ndarray:
    """The heights [m], ``[i, j]`` at ``ORIGIN + CELL (i, j)``."""
    x = ORIGIN[0] + CELL * np.arange(N)
    y = ORIGIN[1] + CELL * np.arange(N)
    X, Y = np.meshgrid(x, y, indexing="ij")
    return 0.25 + 0.02 * np.exp(-((X - 0.35) ** 2 + Y**2) / (2 * 0.04**2))


if __name__ == "__main__":
    np.save(Path(__file__).with_name("bump.npy"), bump())
