"""The 3D multibody car: data files (:mod:`.data`), the template that turns them
into a multibody model (:mod:`.template`) and the suspension kinematic curves
(:mod:`.curves`)."""

from __future__ import annotations

# the modules load on first use, so that registering ``evcosim car-curves`` (car3d.cli)
# at command-line start does not import the multibody kernels
_FROM = {"data": ("CarData", "built_in_cars", "load_car"),
         "template": ("SUSPENSIONS", "car_model", "hand_wheel_to_rack", "layout", "static_checks")}

__all__ = sorted(n for names in _FROM.values() for n in names)


def __getattr__(name):
    for module, names in _FROM.items():
        if name in names:
            from importlib import import_module
            return getattr(import_module(f".{module}", __name__), name)
    raise AttributeError(name)
