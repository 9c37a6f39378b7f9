"""Heat loss of a lava column (effect ``cooling``).

A column of thickness ``h`` and depth-averaged temperature ``T`` loses heat through its
surface by radiation and convection and, optionally, through its base by conduction
into the ground across a boundary layer of thickness ``d_g``:

``rho c_p h dT/dt = -[eps sigma (T^4 - T_a^4) + h_c (T - T_a) + k_g (T - T_a) / d_g]``.

The losses are per unit area, the heat content per unit area grows with ``h``: thick lava
stays hot. The column is taken as well mixed, so ``T`` is also the temperature its
surface radiates at (the model's surface temperature). The ODE is integrated per
particle with classical Runge-Kutta sub-steps, each changing ``T - T_a`` by at most
about 1 %, so that the result follows the ODE for any solver step.

References
----------
Griffiths, R. W. (2000). The dynamics of lava flows. Annu. Rev. Fluid Mech. 32, 477-518.
https://doi.org/10.1146/annurev.fluid.32.1.477
Harris, A. J. L., & Rowland, S. K. (2001). FLOWGO: a kinematic thermo-rheological model
for lava flowing in a channel. Bull. Volcanol. 63, 20-44. https://doi.org/10.1007/s004450000120
"""

import math

import numba as nb

from .._jit import JIT

STEFAN_BOLTZMANN = 5.670374419e-8  # W m-2 K-4


@nb.njit(inline="always", **JIT)
def heat_loss(t, t_ambient, emissivity, convective, ground):
    """Heat flux out of a column at temperature ``t`` (W m-2).

    ``ground = k_g / d_g`` (W m-2 K-1).
    """
    return emissivity * STEFAN_BOLTZMANN * (t**4 - t_ambient**4) + (convective + ground) * (
        t - t_ambient
    )


@nb.njit(**JIT)
def cool(
    thickness,
    temperature,
    dt,
    density,
    heat_capacity,
    t_ambient,
    emissivity,
    convective,
    ground,
    out,
):
    """Advance each particle's temperature (K) by ``dt`` (s) under its heat losses.

    Parameters
    ----------
    thickness : ndarray of float, shape (n,)
        Column thickness (m), held fixed over the step.
    temperature : ndarray of float, shape (n,)
        Temperature at the start of the step (K).
    dt : float
        Step (s).
    density, heat_capacity : float
        ``rho`` (kg m-3) and ``c_p`` (J kg-1 K-1).
    t_ambient : float
        Ambient temperature (K).
    emissivity, convective, ground : float
        ``eps`` (1), ``h_c`` (W m-2 K-1), ``k_g / d_g`` (W m-2 K-1).
    out : ndarray of float, shape (n,)
        Written and returned (may be ``temperature``).
    """
    for i in range(thickness.shape[0]):
        t = temperature[i]
        c = density * heat_capacity * max(thickness[i], 1e-6)
        excess = t - t_ambient
        if excess <= 0.0:
            out[i] = t
            continue
        rate = (
            heat_loss(t, t_ambient, emissivity, convective, ground) / c
        )  # K s-1, largest at the start
        n_sub = min(max(int(math.ceil(dt * rate / (0.01 * excess))), 1), 100_000)
        h = dt / n_sub
        for _ in range(n_sub):
            k1 = -heat_loss(t, t_ambient, emissivity, convective, ground) / c
            k2 = -heat_loss(t + 0.5 * h * k1, t_ambient, emissivity, convective, ground) / c
            k3 = -heat_loss(t + 0.5 * h * k2, t_ambient, emissivity, convective, ground) / c
            k4 = -heat_loss(t + h * k3, t_ambient, emissivity, convective, ground) / c
            t = t + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        out[i] = max(t, t_ambient)
    return out
