"""The 3D multibody car: data files (:mod:`.data`), the template that turns them
into a multibody model (:mod:`.template`) and the suspension kinematic curves
(:mod:`.curves`)."""

from ..._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "data": ("CarData", "built_in_cars", "load_car"),
    "template": ("SUSPENSIONS", "car_model", "hand_wheel_to_rack", "layout", "static_checks"),
})
