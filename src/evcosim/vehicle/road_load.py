"""Road-load parameters shared by every vehicle model (and the bench), so that the
longitudinal car, the bench and the multibody car use the same data.

    F_road(V) = 0.5 rho Cx Af V |V| + (f0 + fv |V|^n) m g cos(theta) + m g sin(theta)
"""

from __future__ import annotations

from ..params import Param

ROAD_LOAD = (
    Param("mass_kg", 1500.0, "kg", "vehicle mass", lo=0.0, lo_open=True),
    Param("Cx", 0.30, "-", "aerodynamic drag coefficient", lo=0.0),
    Param("frontal_area_m2", 2.2, "m^2", "frontal area", lo=0.0),
    Param("air_density_kgm3", 1.225, "kg/m^3", "air density", lo=0.0),
    Param("g_mps2", 9.81, "m/s^2", "gravitational acceleration", lo=0.0, lo_open=True),
    Param("f0", 0.012, "-", "rolling resistance coefficient, constant part", lo=0.0),
    Param("fv", 0.0, "(s/m)^n", "rolling resistance coefficient, speed part fv |V|^n", lo=0.0),
    Param("fv_exponent", 2.5, "-", "exponent n of the speed part", lo=0.0),
    Param("grade_percent", 0.0, "%", "road grade, 100 tan(theta) (uphill positive)", lo=-100.0, hi=100.0),
    Param("wheel_radius_m", 0.437264, "m", "tyre rolling radius", lo=0.0, lo_open=True),
    Param("v_eps_mps", 0.01, "m/s", "regularisation speed of the resisting-force sign", lo=0.0, lo_open=True),
)
