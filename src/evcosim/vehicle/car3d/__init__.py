"""The 3D multibody car: data files (:mod:`.data`), the template that turns them
into a multibody model (:mod:`.template`) and the suspension kinematic curves
(:mod:`.curves`)."""

from .data import CarData, built_in_cars, load_car
from .template import SUSPENSIONS, car_model, hand_wheel_to_rack, layout, static_checks

__all__ = ["CarData", "SUSPENSIONS", "built_in_cars", "car_model", "hand_wheel_to_rack", "layout", "load_car",
           "static_checks"]
