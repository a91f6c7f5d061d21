"""Angles on the circle: 2 pi, wrapping to [-pi, pi), and the uniform heading density.

Angles are radians; headings are measured from +x, counter-clockwise.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi
#: The density of a uniform heading on the circle, 1 / (2 pi) (1/rad).
UNIFORM_DENSITY = 1.0 / TWO_PI


def wrap_angle(angle):
    """Angle(s) wrapped to [-pi, pi).

    Parameters
    ----------
    angle : float or array_like
        Angles, rad.

    Returns
    -------
    numpy.ndarray
        The angles wrapped to [-pi, pi), rad, of the input's shape (a 0-d array for a scalar).
    """
    return np.mod(np.asarray(angle, dtype=float) + math.pi, TWO_PI) - math.pi


@njit(cache=True)
def wrap_angle_scalar(x):
    """One angle x (rad) wrapped to [-pi, pi), compiled (a few subtractions for the usual small offsets, modulo
    otherwise); for Numba kernels."""
    two_pi = 2.0 * math.pi
    if x >= math.pi or x < -math.pi:
        if abs(x) < 8.0 * math.pi:
            while x >= math.pi:
                x -= two_pi
            while x < -math.pi:
                x += two_pi
        else:
            x = (x + math.pi) % two_pi - math.pi
    return x
