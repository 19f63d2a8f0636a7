"""Placement of the parts of a blank in one plane: side by side, without overlap.

One rule for every front end (the solver's separate patches, ``blank.develop``'s parts, the
FreeCAD workbench): parts go left to right in the given order, each bottom-aligned at
``y = 0``, with a fixed gap between the bounding boxes of neighbours.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError


def side_by_side(bounds, gap: float) -> np.ndarray:
    """Translations that lay parts out left to right, bottom-aligned at y = 0.

    Parameters
    ----------
    bounds : (k, 4) float
        ``[xmin, ymin, xmax, ymax]`` of every part, in placement order.
    gap : float
        Distance between the right edge of a part and the left edge of the next (>= 0).

    Returns
    -------
    (k, 2) float
        ``offsets[i]`` moves part ``i``: its box becomes
        ``[x_i, 0, x_i + width_i, height_i]`` with ``x_0 = 0`` and
        ``x_{i+1} = x_i + width_i + gap``.

    Examples
    --------
    >>> side_by_side([[1.0, 2.0, 3.0, 5.0], [-1.0, -1.0, 0.0, 0.0]], 0.5)
    array([[-1. , -2. ],
           [ 3.5,  1. ]])
    """
    b = np.asarray(bounds, dtype=float).reshape(-1, 4)
    if not np.isfinite(b).all() or (b[:, 2] < b[:, 0]).any() or (b[:, 3] < b[:, 1]).any():
        raise InputError("part bounds must be finite [xmin, ymin, xmax, ymax] with xmin <= xmax, ymin <= ymax")
    if not (np.isfinite(gap) and gap >= 0):
        raise InputError(f"the gap between parts must be finite and >= 0, got {gap}")
    advance = (b[:, 2] - b[:, 0]) + gap  # width + gap, summed in order (the cumsum is sequential)
    x = np.zeros(len(b))
    np.cumsum(advance[:-1], out=x[1:])
    return np.stack([x - b[:, 0], -b[:, 1]], axis=1)
