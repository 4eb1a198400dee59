"""The registry of integrators: name -> class, and :func:`get_solver`."""

from __future__ import annotations

from ..errors import ConfigError
from .cvode import CvodeAdams, CvodeBDF
from .cvode_native import NativeCvodeAdams, NativeCvodeBDF
from .rk4 import RK4
from .rosenbrock import Rosenbrock23
from .scipy_ivp import ScipyBDF, ScipyDOP853, ScipyLSODA, ScipyRadau, ScipyRK23, ScipyRK45
from .trapezoid import Trapezoid

SOLVERS: dict[str, type] = {
    "rk4": RK4,
    "rk45": ScipyRK45,
    "rk23": ScipyRK23,
    "dop853": ScipyDOP853,
    "radau": ScipyRadau,
    "bdf": ScipyBDF,
    "lsoda": ScipyLSODA,
    "cvode-bdf": NativeCvodeBDF,
    "cvode-adams": NativeCvodeAdams,
    "cvode-bdf-py": CvodeBDF,
    "cvode-adams-py": CvodeAdams,
    "rosenbrock23": Rosenbrock23,
    "trapezoid": Trapezoid,
}


def check_name(name, *, key: str | None = "solver.method", source: str | None = None,
               line: int | None = None) -> str:
    """``name`` if it is a registered integrator, else a ConfigError listing them."""
    if not isinstance(name, str) or name not in SOLVERS:
        raise ConfigError(f"unknown integrator {name!r}", key=key, source=source, line=line,
                          allowed=", ".join(SOLVERS))
    return name


def get_solver(name: str):
    """A new instance of the integrator registered as ``name``."""
    return SOLVERS[check_name(name)]()   # an error inside the constructor is its own, not "unknown solver"
