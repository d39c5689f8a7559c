"""Independent closed-form models for the closed-loop tests (no Newton)."""

import numpy as np


def circle_intersection(q, y, mode=1):
    """Independent forward model: the upper intersection of the two distal circles."""
    D, La1, Lb1, La2, Lb2 = y
    A1 = np.stack([-D / 2 + La1 * np.cos(q[:, 0]), La1 * np.sin(q[:, 0])], axis=1)
    A2 = np.stack([D / 2 + La2 * np.cos(q[:, 1]), La2 * np.sin(q[:, 1])], axis=1)
    d = np.linalg.norm(A2 - A1, axis=1)
    a = (Lb1**2 - Lb2**2 + d**2) / (2 * d)
    h = np.sqrt(Lb1**2 - a**2)
    u = (A2 - A1) / d[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    return A1 + a[:, None] * u + mode * h[:, None] * n
