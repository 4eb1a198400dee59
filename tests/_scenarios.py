"""Groups of the built-in scenarios the tests run."""

from evcosim.scenarios.loader import built_in_names

#: the 3D car's manoeuvres: tests/integration/test_car_scenarios.py runs each (some
#: shortened) and checks its figures; the suites over every built-in scenario leave
#: them out (their full runs are long, and a coasting manoeuvre books little energy)
CAR_MANOEUVRES = ("car-pedal-cycle", "car-cycle", "step-steer", "constant-radius", "sine-with-dwell",
                  "double-lane-change", "bump")


def general_scenarios() -> list:
    """The built-in scenarios other than the car's manoeuvres."""
    return [n for n in built_in_names() if n not in CAR_MANOEUVRES]

def vehicle_scenarios() -> list:
    """The general scenarios that drive a vehicle, not a component on its own
    (``scenario.component``: no vehicle, no weak coupling)."""
    from evcosim.scenarios.loader import load_scenario
    return [n for n in general_scenarios() if not load_scenario(n).raw["scenario"].get("component")]
