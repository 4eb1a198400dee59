"""Magic Formula tyres read from TYDEX ``.tir`` files.

Layers: :mod:`~evcosim.vehicle.tyre.tir` reads a property file into frozen SI data
(:class:`~evcosim.vehicle.tyre.tir.TyreData`) and ships the two reference sets;
:mod:`~evcosim.vehicle.tyre.mf` turns it into a flat coefficient array and
evaluates the steady-state forces and moments as compiled functions;
:mod:`~evcosim.vehicle.tyre.transient` gives the relaxation-length slip states.

Typical use::

    from evcosim.vehicle.tyre import shipped_tyre, coefficient_array, forces
    p = coefficient_array(shipped_tyre("205/60R15"), side="right")
    fx, fy, mz = forces(p, 0.05, 0.02, 4000.0, 0.0, 1.0, 1.0)
"""

from __future__ import annotations

# the modules load on first use, so that registering ``evcosim tyre`` (tyre.cli) at
# command-line start does not import numba
_FROM = {"mf": ("coefficient_array", "combined_weights", "forces", "fx_pure", "fy_pure", "mirrored",
                "mz_pure", "offset_fade", "overturning_moment", "rolling_moment", "slip_stiffnesses"),
         "tir": ("DEFAULT_TYRE", "SHIPPED", "TyreData", "borrow_blocks", "load_tyre", "read_tir",
                 "shipped_tyre"),
         "transient": ("effective_slips", "low_speed_damping", "relaxation_lengths", "slip_rates")}

__all__ = sorted(n for names in _FROM.values() for n in names)


def __getattr__(name):
    for module, names in _FROM.items():
        if name in names:
            from importlib import import_module
            return getattr(import_module(f".{module}", __name__), name)
    raise AttributeError(name)
