"""Physical constants shared by the laws of :mod:`lavahazard.physics`."""

#: Stefan-Boltzmann constant (W m-2 K-4), CODATA 2018 (exact).
STEFAN_BOLTZMANN = 5.670374419e-8
