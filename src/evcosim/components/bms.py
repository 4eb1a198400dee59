r"""Battery management: the drive's torque request derated at the pack's limits.

Between the gas pedal and the drive's controller, the request is scaled by

.. math::

    k = \min(k_{SOC}, k_U, k_I), \qquad g_{out} = k\, g

each factor a C1 smoothstep :math:`s(x)` (0 below 0, 1 above 1, :math:`x^2 (3 - 2x)`
between) so that the derating does not kink the right-hand side:

* SOC: :math:`k_{SOC} = s\big((\mathrm{SOC} - \mathrm{SOC}_{min}) / (\mathrm{SOC}_{start} -
  \mathrm{SOC}_{min})\big)`, from ``soc_derate_start`` down to the battery's
  ``soc_min``;
* voltage: :math:`k_U = s\big((U_f / N_s - U_{min}) / \Delta U\big)`, the measured
  terminal voltage per cell above ``U_min_cell_V`` by the band ``U_band_cell_V``;
* current: :math:`k_I = s\big((I_{max} - I_f) / (0.1\, I_{max})\big)`, the measured
  pack current below ``I_max_A`` by a tenth of it.

The voltage and current are measured through first-order filters,
:math:`\tau \dot U_f = U - U_f` and :math:`\tau \dot I_f = I - I_f` (a sensor and its
filter; they also keep the request independent of the bus values being solved, so
there is no algebraic loop). A limit at 0 is off; with all three off the powertrain
has no BMS. Derating acts on the gas only: braking is the driver's, and what the
derating cannot prevent (the SOC limit while braking, a pack that still cannot
deliver) keeps ``battery.on_soc_limit`` and the bus's power-limit event. A run that
derated says so in the summary's warnings.

Subsystem (:func:`build`): states ``U_f`` [V], ``I_f`` [A]; inputs ``gas`` [-],
``SOC`` [-], ``U_batt`` [V] and ``I_batt`` [A] (the last two read by the filters'
derivatives only); outputs ``gas_out`` [-] and ``derate`` (k) [-].
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import ConfigError
from ..params import Param, Schema
from ..subsystem import Subsystem
from .controllers import smoothstep

SCHEMA = Schema("bms", [
    Param("soc_derate_start", 0.0, "-", "SOC below which the drive's torque fades to zero at battery.soc_min "
          "(0: off)", lo=0.0, hi=1.0),
    Param("U_min_cell_V", 0.0, "V", "terminal voltage per cell below which the torque fades (0: off)", lo=0.0),
    Param("U_band_cell_V", 0.1, "V", "the voltage band of the fade, per cell", lo=0.0, lo_open=True),
    Param("I_max_A", 0.0, "A", "pack discharge current above which the torque fades, over a tenth of it (0: off)",
          lo=0.0),
    Param("tau_s", 0.1, "s", "time constant of the voltage and current measurement", lo=0.0, lo_open=True),
], doc="battery management: the torque request derated at the pack's SOC, voltage and current limits")

STATES = ("U_f", "I_f")
INPUTS = ("gas", "SOC", "U_batt", "I_batt")
OUTPUTS = ("gas_out", "derate")
UNITS = dict(U_f="V", I_f="A", gas="-", SOC="-", U_batt="V", I_batt="A", gas_out="-", derate="-")
P_SOC0, P_SOC1, P_UMIN, P_UBAND, P_IMAX, P_TAU = range(6)


def active(c: dict) -> bool:
    """Whether the resolved ``[bms]`` section sets any limit."""
    return c["soc_derate_start"] > 0.0 or c["U_min_cell_V"] > 0.0 or c["I_max_A"] > 0.0


@njit(cache=True, inline="always")
def derate(x, soc, p):
    k = 1.0
    if p[P_SOC1] > p[P_SOC0]:
        k = min(k, smoothstep((soc - p[P_SOC0]) / (p[P_SOC1] - p[P_SOC0])))
    if p[P_UMIN] > 0.0:
        k = min(k, smoothstep((x[0] - p[P_UMIN]) / p[P_UBAND]))
    if p[P_IMAX] > 0.0:
        k = min(k, smoothstep((p[P_IMAX] - x[1]) / (0.1 * p[P_IMAX])))
    return k


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    k = derate(x, u[1], p)
    v[0] = k * u[0]
    v[1] = k


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    dx[0] = (u[2] - x[0]) / p[P_TAU]
    dx[1] = (u[3] - x[1]) / p[P_TAU]


def build(c: dict, b: dict, *, U0: float, name: str = "bms") -> Subsystem:
    """The BMS from the resolved ``[bms]`` and ``[battery]`` sections; ``U0`` [V] the
    pack's voltage at the start (the measurement starts settled, at no current)."""
    if c["soc_derate_start"] and c["soc_derate_start"] <= b["soc_min"]:
        raise ConfigError(f"{c['soc_derate_start']} is not above battery.soc_min = {b['soc_min']}",
                          key="bms.soc_derate_start", allowed=f"({b['soc_min']}, 1], or 0 (off)")
    ns = b["n_series"]
    p = np.array([b["soc_min"], c["soc_derate_start"] or b["soc_min"], ns * c["U_min_cell_V"],
                  ns * c["U_band_cell_V"], c["I_max_A"], c["tau_s"]])
    return Subsystem(name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS, params=p,
                     x0=np.array([U0, 0.0]), derivatives=derivatives, outputs_fn=outputs,
                     feedthrough=("gas", "SOC"), atol=np.array([1e-2, 1e-2]))


def derating_warnings(t, cols: dict, pt: str = "powertrain") -> list[str]:
    """The summary's warning of a run whose torque request was derated: for how long
    (the time with k below 0.99) and the least factor."""
    k = cols.get(f"{pt}.derate")
    if k is None or not t.size or np.min(k) >= 0.99:
        return []
    low = k < 0.99
    dt = np.diff(t, append=t[-1])
    return [f"the battery management derated the torque request for {float(np.sum(dt[low])):.4g} s "
            f"(least factor {float(np.min(k)):.3g}, from t = {float(t[np.argmax(low)]):.4g} s): the pack reached "
            "a limit of the [bms] section"]
