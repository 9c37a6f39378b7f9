"""A crusted lava surface (effect ``crust``): the core radiates and convects through a cool crust.

Without it, a column is well mixed and loses heat from its core temperature ``T``
(:mod:`lavahazard.physics.thermal`). Real basalt flows are covered by a crust a few hundred
degrees colder than their core, broken where the flow shears it; the crust insulates the core,
and that is why channel- and sheet-fed basalt travels kilometres over days. The crust here is
FLOWGO's (Harris & Rowland 2001): a share ``f`` of the surface is crust at ``T_c``, the rest
exposes the core, and the surface radiates and convects at the effective temperature

``T_e^4 = f T_c^4 + (1 - f) T^4``,

``q = eps sigma [f (T_c^4 - T_a^4) + (1 - f)(T^4 - T_a^4)]``
``+ h_c (T_e - T_a) + (k_g / d_g)(T - T_a)``

(radiation from crust and cracks, convection from the effective surface, conduction from the
core into the ground), which cools the core: ``rho c_p h dT/dt = -q``.

- **Crust cover** (Harris & Rowland 2001, eq. 19): ``f = f_c exp(-a |u|)``, a crust torn open as
  the flow speeds up; their poorly insulated Mauna Loa channel has ``f_c = 0.9``,
  ``a = 0.16 s m-1`` (the defaults), their heavily crusted one ``f_c = 1``, ``a = 0.00756 s m-1``.
- **Crust temperature** (Hon et al. 1994, the form of FLOWGO 2012, Harris & Rowland 2015):
  ``T_c = 303 C - 140 C log10(t / 1 h)``, ``t`` the age of the surface, here the time since the
  particle left the vent: about 580 C after a minute, 300 C after an hour, 160 C after ten, never
  above the core nor below the air.

What it leaves out: the crust's strength (it adds no yield strength), its thickness (the crust's
temperature law stands for the conduction through it) and the tearing of a crust by shear other
than through ``|u|``.

References
----------
Harris, A. J. L., & Rowland, S. K. (2001). FLOWGO: a kinematic thermo-rheological model for lava
flowing in a channel. Bull. Volcanol. 63, 20-44. https://doi.org/10.1007/s004450000120
Harris, A. J. L., & Rowland, S. K. (2015). FLOWGO 2012: an updated framework for
thermorheological simulations of channel-contained lava. In Hawaiian Volcanoes: From Source to
Surface, AGU Geophys. Monogr. 208, 457-481. https://doi.org/10.1002/9781118872079.ch21
Hon, K., Kauahikaua, J., Denlinger, R., & Mackay, K. (1994). Emplacement and inflation of
pahoehoe sheet flows. Geol. Soc. Am. Bull. 106, 351-370.
https://doi.org/10.1130/0016-7606(1994)106<0351:EAIOPS>2.3.CO;2
"""

import math

import numba as nb

from .._jit import JIT
from .constants import STEFAN_BOLTZMANN

#: Hon et al. (1994): crust surface temperature one hour after emplacement (K) and its fall per
#: decade of age (K).
CRUST_TEMPERATURE_AT_1H = 303.0 + 273.15
CRUST_COOLING_PER_DECADE = 140.0


@nb.njit(inline="always", **JIT)
def crust_temperature(age, t_core, t_ambient):
    """Surface temperature (K) of a crust ``age`` seconds old over a core at ``t_core`` (K)."""
    if age <= 0.0:
        return t_core
    tc = CRUST_TEMPERATURE_AT_1H - CRUST_COOLING_PER_DECADE * math.log10(age / 3600.0)
    return min(max(tc, t_ambient), t_core)


@nb.njit(inline="always", **JIT)
def crust_cover(speed, cover, decay):
    """Share of the surface that is crust, ``f_c exp(-a |u|)`` (1)."""
    return cover * math.exp(-decay * speed)


@nb.njit(inline="always", **JIT)
def crusted_heat_loss(t, age, f, t_ambient, emissivity, convective, ground):
    """Heat flux (W m-2) out of a crusted column with core ``t`` (K), crust cover ``f``."""
    tc = crust_temperature(age, t, t_ambient)
    ta4 = t_ambient**4
    t4 = t**4
    tc4 = tc**4
    te = (f * tc4 + (1.0 - f) * t4) ** 0.25
    radiation = emissivity * STEFAN_BOLTZMANN * (f * (tc4 - ta4) + (1.0 - f) * (t4 - ta4))
    return radiation + convective * (te - t_ambient) + ground * (t - t_ambient)
