r"""FASTSim, set to an evcosim car's road load, for side-by-side runs.

FASTSim (the package ``fastsim``, version 3, from the U.S. National Renewable
Energy Laboratory) is the tool most used for the energy of an electric car on a
cycle. It is backward-facing: the car follows the cycle's speed exactly, and each
1 s step takes the power the trace asks for. Its road load on step k, with the
speed piecewise linear between the cycle's rows:

.. math::

    P_{drag,k} = \tfrac{1}{2} \rho_F C_d A \bar v_k^3, \qquad
    P_{rr,k} = m\, g_F\, C_{rr} \bar v_k, \qquad \bar v_k = \tfrac{1}{2}(v_{k-1} + v_k)

with :math:`g_F = 9.8` m/s^2 and its own air density :math:`\rho_F`, which this
module reads back from the drag power of a run (:func:`air_density`: 1.1728 kg/m^3
with FASTSim 3.1 on its sea-level default, though its state reports 1.2). evcosim's
car is forward-facing: a driver model follows the cycle through the pedals, and the
road load is integrated along the speed that results (``vehicle.E_aero``,
``vehicle.E_roll``). The two energies then differ by the driver's tracking error
and by FASTSim's step average against the exact integral.

:func:`vehicle` takes FASTSim's bundled battery-electric car (:data:`BASE`, whose
powertrain only carries the load here) and sets its mass, drag coefficient,
frontal area, rolling coefficient, wheel radius and wheel inertia to an evcosim
``[vehicle]`` section; :func:`matched_overrides` gives the evcosim settings of
gravity and air density that match FASTSim's. Install with
``pip install "evcosim[peers]"``.
"""

from __future__ import annotations

import numpy as np

from ..cycles import Cycle

BASE = "2022_Renault_Zoe_ZE50_R135.yaml"
"""FASTSim's bundled battery-electric car that :func:`vehicle` starts from."""
G_FASTSIM = 9.8   # m/s^2, FASTSim's gravity (read back in the tests from its rolling power)


def require():
    """The ``fastsim`` module, or an ImportError that says how to install it."""
    try:
        import fastsim
    except ImportError as exc:  # pragma: no cover - the message is the point
        raise ImportError("FASTSim is not installed: pip install \"evcosim[peers]\" "
                          "(the package fastsim >= 3.1)") from exc
    return fastsim


def vehicle(road: dict):
    """A FASTSim ``Vehicle`` with the road load of the resolved evcosim section
    ``road`` (mass [kg], Cx, frontal area [m^2], f0, wheel radius [m], wheel
    inertia [kg m^2] per wheel). A speed-dependent rolling term (``fv``) or a grade
    has no FASTSim counterpart and is refused."""
    fsim = require()
    for k in ("fv", "grade_percent"):
        if road.get(k, 0.0):
            raise ValueError(f"vehicle.{k} = {road[k]!r} has no FASTSim counterpart (allowed: 0)")
    d = fsim.Vehicle.from_resource(BASE).to_dict()
    d["mass_kilograms"] = float(road["mass_kg"])
    d["chassis"].update(drag_coef=float(road["Cx"]), frontal_area_square_meters=float(road["frontal_area_m2"]),
                        wheel_rr_coef=float(road["f0"]), wheel_radius_meters=float(road["wheel_radius_m"]),
                        wheel_inertia_kilogram_square_meters=float(road.get("wheel_inertia_kgm2", 0.0)))
    return fsim.Vehicle.from_dict(d)


def cycle(cyc: Cycle):
    """FASTSim's ``Cycle`` of an evcosim cycle (times from 0 s, speeds [m/s])."""
    fsim = require()
    return fsim.Cycle.from_dict(dict(time_seconds=(cyc.t - cyc.t[0]).tolist(),
                                     speed_meters_per_second=cyc.v.tolist()))


def run(road: dict, cyc: Cycle):
    """Build FASTSim's vehicle, cycle and simulation and run it, as a user would:
    the returned ``SimDrive`` holds its history."""
    fsim = require()
    sd = fsim.SimDrive(vehicle(road), cycle(cyc))
    sd.run()
    return sd


def _history(sd) -> dict:
    return sd.to_dict()["veh"]["history"]


def energies(sd) -> dict:
    """FASTSim's road-load energies [J] and distance [m] over the run."""
    h = _history(sd)
    return dict(aero=float(h["energy_drag_joules"][-1]), rolling=float(h["energy_rr_joules"][-1]),
                distance=float(h["dist_meters"][-1]))


def air_density(sd) -> float:
    """The air density [kg/m^3] FASTSim's drag power implies: the median over the
    steps with drag power above 100 W of P_drag / (1/2 Cd A vbar^3)."""
    d = sd.to_dict()["veh"]
    h, c = d["history"], d["chassis"]
    v = np.asarray(h["speed_ach_meters_per_second"])
    vbar = 0.5 * (v[1:] + v[:-1])
    p = np.asarray(h["pwr_drag_watts"])[1:]
    on = p > 100.0
    return float(np.median(p[on] / (0.5 * c["drag_coef"] * c["frontal_area_square_meters"] * vbar[on] ** 3)))


def matched_overrides(sd) -> list[str]:
    """The evcosim overrides that give its car FASTSim's gravity and air density."""
    return [f"vehicle.g_mps2={G_FASTSIM!r}", f"vehicle.air_density_kgm3={air_density(sd)!r}"]
