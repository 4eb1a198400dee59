"""evcosim: forward-facing dynamic simulation of electric vehicles.

Subsystems (powertrain components, vehicle models, drivers) of one common shape
(:class:`evcosim.subsystem.Subsystem`) are coupled tightly (one compiled right-hand
side, one integrator) or weakly, integrated by a suite of solvers behind one
protocol, and reported as time series, a summary and an energy audit.
"""

from ._cache import configure_numba_cache as _configure_numba_cache

_configure_numba_cache()

__version__ = "0.1.0"
