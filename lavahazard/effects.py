"""Which physical effects a scene calls for, and which compiled code that selects.

The scene's ``[physics] effects`` list becomes an :class:`Effects` record of flags; the
solver reads it once, when it is built, and from then on runs only the kernels of the
effects that are on:

=========================  =======================================  ================================
effect                     what runs                                kernels (compiled lazily)
=========================  =======================================  ================================
``viscous``                Newtonian lubrication mobility           ``sph.motion``
                           (always there)
``bingham``                rheology mode ``BINGHAM`` in the         ``physics.rheology``
                           motion kernel
``cooling``                per-particle temperature, surface        ``physics.thermal.cool``
                           heat loss
``crust``                  the surface is a crust (FLOWGO): the     ``physics.crust``
                           core loses heat through it
``heat_diffusion``         SPH conduction between neighbours        ``sph.conduction``
``temperature_viscosity``  viscosity / yield strength from          ``physics.viscosity``
                           temperature
``solidification``         cold or arrested particles freeze        ``sph.deposition``
                           into terrain
``inertia``                shallow-water momentum with basal drag   ``sph.motion.inertial_velocity``
=========================  =======================================  ================================

Numba compiles a kernel the first time it is called, and the solver never calls the
kernel of an effect that is off: an isothermal scene neither compiles nor runs the heat
equation (``tests/test_effects.py`` checks the compiled signatures). The rheology is an
integer mode of the one motion kernel (a loop-invariant branch), not a closure over
jitted functions, so every kernel stays ``cache=True`` (numba_celltree issue #79).
"""

from __future__ import annotations

from dataclasses import dataclass

from .physics.rheology import BINGHAM, NEWTONIAN

__all__ = ["Effects"]


@dataclass(frozen=True)
class Effects:
    """The effects of a scene, as flags.

    Attributes
    ----------
    bingham, cooling, crust, heat_diffusion, temperature_viscosity, solidification, inertia : bool
    """

    bingham: bool = False
    cooling: bool = False
    crust: bool = False
    heat_diffusion: bool = False
    temperature_viscosity: bool = False
    solidification: bool = False
    inertia: bool = False

    @classmethod
    def from_names(cls, names) -> Effects:
        """Build from ``[physics] effects`` names (validated by the scenario)."""
        names = set(names)
        return cls(**{f: f in names for f in cls.__dataclass_fields__})

    @property
    def rheology(self) -> int:
        """Rheology mode of :mod:`lavahazard.physics.rheology`."""
        return BINGHAM if self.bingham else NEWTONIAN

    @property
    def names(self) -> tuple[str, ...]:
        """The effects that are on, ``viscous`` first."""
        return ("viscous",) + tuple(f for f in self.__dataclass_fields__ if getattr(self, f))
