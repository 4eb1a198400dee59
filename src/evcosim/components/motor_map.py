r"""Efficiency-map machine: a traction motor and its converter described by data.

For quick energy studies, the drive of backward-facing tools (ADVISOR, FASTSim):
no electrical states, the torque as commanded within an envelope, and the power it
draws from the DC bus from a table of the efficiency of the machine with its
converter. A map file gives, over the speed grid :math:`n_i` [rpm] and the torque
grid :math:`T_j \ge 0` [N m], the efficiency :math:`\eta_{ij}` and the motoring
envelope :math:`T_{max}(n_i)`. With :math:`\eta(n, |T|)` bilinear in the table
(speed and torque held at the grid's ends) and :math:`\omega` the shaft speed:

.. math::

    P_{dc} = \begin{cases} T\omega / \eta(n, |T|) & T\omega \ge 0 \text{ (motoring)} \\
                           T\omega \, \eta(n, |T|) & T\omega < 0 \text{ (generating)} \end{cases}
    \qquad P_{loss} = P_{dc} - T\omega \ge 0

Generating mirrors motoring, envelope and losses alike (the practice of ADVISOR's
maps, whose losses are assumed symmetric). The machine is a constant-power port of
the DC bus (:mod:`.bus`): no channel current, all of its power through the port's
power term. Beyond the grid's top speed the map says nothing: the stop event
``overspeed`` ends the run there, as an error naming the time.

**Torque command** (the controller, :func:`build_control`): gas :math:`g` asks for
:math:`g\,T_{max}(n)` (linear between the grid's speeds); brake :math:`b` for the wheel
torque :math:`b T_{brake,max}`, the rear axle's share by friction, the front share by
regeneration first, :math:`T^* = -\min(T_f \eta_g / i_g, T_{max}(n))\, w(v)` with the
low-speed fade :math:`w`, front friction the rest (series blending, as the other
drives do; :func:`~.controllers.regen_fade`, :func:`~.controllers.friction_brakes`).

**Map files** (TOML; ``motor_map.file`` a built-in name, :data:`BUILT_IN`, or a
path): a ``[map]`` table with ``source`` (text), ``speed_rpm`` (increasing, from 0),
``torque_Nm`` (increasing, from 0), ``torque_max_Nm`` (one per speed, within the
torque grid) and ``efficiency`` (one row per speed, one value per torque, each in
(0, 1]). A value missing, not finite or out of range is refused with the file, the
line and the row.

Built-in map ``fastsim-50kw``: FASTSim's efficiency over output-power fraction
(NREL FASTSim, ``parameters.py``: the large (75 kW) and small (7.5 kW) baseline
curves, the large one raised to a 0.95 peak, blended by
:math:`f = (P_{max} - 7.5)/(75 - 7.5)` for :math:`P_{max}` = 50 kW), laid over
the grid as :math:`\eta(n, T) = \eta_F(T\omega / P_{max})` (linear in the fraction,
held above 1), and the envelope 260 N m up to 50 kW, then constant power to
12 000 rpm (the default PMSM set's envelope, :mod:`.pmsm`). Its rotor inertia is
the section's ``J_kgm2``.

Subsystems: the machine (:func:`build`): inputs ``T_ref`` [N m], ``wm`` [rad/s];
outputs the bus port (``c1`` ... ``I2``, ``P_loss`` [W]: the whole power drawn),
``Tm`` [N m], ``P_dc`` [W], ``P_map_loss`` [W] and ``E_mag`` (0 J: a map stores no
magnetic energy; the powertrain's outputs are the same for every drive); state the
loss integral ``E_map`` [J]. The controller: inputs ``gas``, ``brake``, ``omega_axle``, ``wm``;
outputs ``T_ref``, ``T_brake_front``, ``T_brake_rear`` [N m]; no states.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from .._numeric import bracket, interp1
from ..errors import ConfigError
from ..params import Param, Schema
from ..subsystem import Subsystem
from ..textfile import parse_toml, read_text
from .bus import PORT_IN as PORT
from .controllers import friction_brakes, regen_fade
from .inverter import NO_LIMIT   # the duty range the bus never reaches: the port has no channels
from .transmission import axle_torque

HERE = Path(__file__).resolve().parent / "maps"
BUILT_IN = {"fastsim-50kw": "fastsim-50kw.toml"}
RPM = math.pi / 30.0

SCHEMA = Schema("motor_map", [
    Param("file", "fastsim-50kw", "-", "efficiency map: a built-in name (fastsim-50kw) or a TOML file path",
          kind="str"),
    Param("J_kgm2", 0.01, "kg m^2", "rotor inertia", lo=0.0),
    Param("regen_cutoff_kmh", 5.0, "km/h", "below this speed no regeneration, friction only", lo=0.0),
    Param("brake_torque_max_Nm", 6000.0, "N m", "total friction brake torque at full pedal (all wheels)", lo=0.0),
    Param("brake_front_share", 0.7, "-", "front axle share of the brake torque", lo=0.0, hi=1.0),
], doc="efficiency-map machine with its converter, and its torque command")


# -- the map file -----------------------------------------------------------------------
_PARSED: dict = {}   # (path, mtime, size) -> the checked map of a file already read


def load_map(name_or_path: str, *, key: str = "motor_map.file", origin: str | None = None) -> dict:
    """The map of a built-in name or a TOML file, checked: ``speed_rpm`` (n,),
    ``torque_Nm`` (m,), ``torque_max_Nm`` (n,), ``efficiency`` (n, m) (read-only
    arrays), ``source``, ``file``. A bad file raises ConfigError naming it, the line
    and the key. A file read before and unchanged since is not parsed again."""
    path = HERE / BUILT_IN[name_or_path] if name_or_path in BUILT_IN else Path(name_or_path)
    if name_or_path not in BUILT_IN and not path.is_file():
        raise ConfigError(f"{name_or_path!r} is neither a built-in map nor a file", key=key, source=origin,
                          allowed=f"{', '.join(BUILT_IN)}, or the path of a TOML map file")
    st = path.stat()
    memo = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if memo not in _PARSED:
        mp = _parse(path)
        for a in mp.values():
            if isinstance(a, np.ndarray):
                a.setflags(write=False)
        _PARSED[memo] = mp
    return _PARSED[memo]


def _parse(path: Path) -> dict:
    from ..scenarios.loader import key_lines, row_line
    src = str(path)
    text = read_text(path, src)
    raw = parse_toml(text, src)
    lines = key_lines(text)

    def bad(k, message, allowed, row=None):
        line = lines.get(f"map.{k}", lines.get("map"))
        if row is not None and line:
            line = row_line(text, line, row) or line
        raise ConfigError(message, key=f"map.{k}", source=src, line=line, allowed=allowed)

    m = raw.get("map")
    if not isinstance(m, dict):
        raise ConfigError("no [map] table", source=src, allowed="a [map] table with speed_rpm, torque_Nm, "
                          "torque_max_Nm, efficiency and source")
    for k in m:
        if k not in ("source", "speed_rpm", "torque_Nm", "torque_max_Nm", "efficiency"):
            bad(k, f"unknown key {k!r}", "source, speed_rpm, torque_Nm, torque_max_Nm, efficiency")

    def vector(k):
        v = m.get(k)
        if not isinstance(v, list) or len(v) < 2 or not all(isinstance(x, (int, float)) and
                                                           not isinstance(x, bool) for x in v):
            bad(k, "missing, or not a list of at least two numbers", "a list of numbers")
        a = np.asarray(v, float)
        if not np.all(np.isfinite(a)):
            bad(k, f"item {int(np.argmin(np.isfinite(a))) + 1} is not finite", "finite numbers")
        return a

    n, T = vector("speed_rpm"), vector("torque_Nm")
    for k, a in (("speed_rpm", n), ("torque_Nm", T)):
        if a[0] != 0.0 or np.any(np.diff(a) <= 0.0):
            bad(k, "must start at 0 and increase strictly", "0 = x_0 < x_1 < ...")
    env = vector("torque_max_Nm")
    if env.size != n.size:
        bad("torque_max_Nm", f"{env.size} values for {n.size} speeds", "one value per speed")
    if np.any(env < 0.0) or np.any(env > T[-1]):
        i = int(np.argmax((env < 0.0) | (env > T[-1])))
        bad("torque_max_Nm", f"item {i + 1} ({env[i]:g} N m) is outside the torque grid",
            f"[0, {T[-1]:g}] N m (the map's torque grid)")
    rows = m.get("efficiency")
    if not isinstance(rows, list) or len(rows) != n.size:
        bad("efficiency", f"needs {n.size} rows (one per speed)", "a list of rows, one per speed")
    eta = np.empty((n.size, T.size))
    for i, r in enumerate(rows):
        if not isinstance(r, list) or len(r) != T.size or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in r):
            bad("efficiency", f"row {i + 1} has holes: it needs {T.size} numbers (one per torque)",
                "rows of one number per torque", row=i)
        eta[i] = r
        if not np.all(np.isfinite(eta[i]) & (eta[i] > 0.0) & (eta[i] <= 1.0)):
            j = int(np.argmin(np.isfinite(eta[i]) & (eta[i] > 0.0) & (eta[i] <= 1.0)))
            bad("efficiency", f"row {i + 1}, item {j + 1}: {eta[i, j]:g} is a hole or out of range",
                "efficiencies in (0, 1]", row=i)
    source = m.get("source")
    if not isinstance(source, str) or not source.strip():
        bad("source", "missing: say where the map comes from", "a text")
    return dict(speed_rpm=n, torque_Nm=T, torque_max_Nm=env, efficiency=eta, source=source, file=src)


def pack(mp: dict) -> np.ndarray:
    """The map packed for the compiled functions: [n, m, speeds [rad/s], torques,
    envelope, efficiency row by row]."""
    return np.concatenate([[mp["speed_rpm"].size, mp["torque_Nm"].size], mp["speed_rpm"] * RPM,
                           mp["torque_Nm"], mp["torque_max_Nm"], mp["efficiency"].ravel()])


@njit(cache=True, inline="always")
def _grid(p, o):
    n, m = int(p[o]), int(p[o + 1])
    w = p[o + 2:o + 2 + n]
    T = p[o + 2 + n:o + 2 + n + m]
    env = p[o + 2 + n + m:o + 2 + 2 * n + m]
    return n, m, w, T, env, o + 2 + 2 * n + m


@njit(cache=True, inline="always")
def envelope(p, o, wm):
    """The motoring torque limit [N m] at shaft speed wm [rad/s] (map packed at p[o:])."""
    n, m, w, T, env, e = _grid(p, o)
    return interp1(abs(wm), w, env)


@njit(cache=True, inline="always")
def efficiency(p, o, wm, Tm):
    """eta(n, |T|), bilinear in the map packed at p[o:]."""
    n, m, w, T, env, e = _grid(p, o)
    i, s = bracket(abs(wm), w)
    j, r = bracket(abs(Tm), T)
    a = p[e + i * m + j]
    b = p[e + i * m + j + 1]
    c = p[e + (i + 1) * m + j]
    d = p[e + (i + 1) * m + j + 1]
    return (1.0 - s) * ((1.0 - r) * a + r * b) + s * ((1.0 - r) * c + r * d)


@njit(cache=True, inline="always")
def dc_power(p, o, wm, Tm):
    """Power drawn from the DC bus [W] (negative: delivered) for torque Tm at wm."""
    P = Tm * wm
    eta = efficiency(p, o, wm, Tm)
    return P / eta if P >= 0.0 else P * eta


# -- the machine ------------------------------------------------------------------------
STATES = ("E_map",)
INPUTS = ("T_ref", "wm")
OUTPUTS = (*PORT, "Tm", "P_dc", "P_map_loss", "E_mag")
UNITS = dict(E_map="J", T_ref="N m", wm="rad/s", c1="V", d1="-", lo1="-", hi1="-", I1="A", c2="V", d2="-",
             lo2="-", hi2="-", I2="A", P_loss="W", Tm="N m", P_dc="W", P_map_loss="W", E_mag="J")
ENERGY = (("machine and converter loss (map)", "state", "E_map", 1),)


@njit(cache=True, inline="always")
def outputs(t, x, u, p, v):
    Tm, wm = u[0], u[1]
    P = dc_power(p, 1, wm, Tm)
    for k in range(10):
        v[k] = 0.0
    v[2], v[3], v[7], v[8] = -NO_LIMIT, NO_LIMIT, -NO_LIMIT, NO_LIMIT
    v[10] = P
    v[11] = Tm
    v[12] = P
    v[13] = P - Tm * wm
    v[14] = 0.0


@njit(cache=True, inline="always")
def derivatives(t, x, u, p, dx):
    dx[0] = dc_power(p, 1, u[1], u[0]) - u[0] * u[1]


@njit(cache=True, inline="always")
def outputs_derivatives(t, x, u, p, v, dx):
    outputs(t, x, u, p, v)
    dx[0] = v[13]


@njit(cache=True, inline="always")
def events(t, x, u, p, g):
    g[0] = p[0] - abs(u[1])


def build(mp: dict, *, name: str = "motor") -> Subsystem:
    """The machine from a checked map (:func:`load_map`)."""
    packed = pack(mp)
    w_top = mp["speed_rpm"][-1] * RPM
    return Subsystem(
        name=name, states=STATES, inputs=INPUTS, outputs=OUTPUTS, units=UNITS,
        params=np.concatenate([[w_top], packed]), x0=np.zeros(1), derivatives=derivatives, outputs_fn=outputs,
        outputs_derivatives_fn=outputs_derivatives, feedthrough=INPUTS, quadrature=STATES, atol=np.ones(1),
        events_fn=events, event_names=("overspeed",),
        event_messages=(f"the motor passed the map's top speed, {mp['speed_rpm'][-1]:g} rpm ({mp['file']})",),
        meta=dict(energy=ENERGY, event_actions=dict(overspeed="error"), map_file=mp["file"],
                  map_source=mp["source"]))


# -- the controller ---------------------------------------------------------------------
CTRL_INPUTS = ("gas", "brake", "omega_axle", "wm")
CTRL_OUTPUTS = ("T_ref", "T_brake_front", "T_brake_rear")
CTRL_UNITS = dict(gas="-", brake="-", omega_axle="rad/s", wm="rad/s", T_ref="N m", T_brake_front="N m",
                  T_brake_rear="N m")
C_VCUT, C_TBMAX, C_FRONT, C_RW, C_IG, C_ETA = range(6)
C_MAP = 6


@njit(cache=True, inline="always")
def control_outputs(t, x, u, p, v):
    gas, brake, w_axle, wm = u[0], u[1], u[2], u[3]
    T_env = envelope(p, C_MAP, wm)
    if brake > 0.0:
        fade = regen_fade(w_axle, p[C_RW], p[C_VCUT])
        T_ref = -min(brake * p[C_TBMAX] * p[C_FRONT] * p[C_ETA] / p[C_IG], T_env) * fade
    else:
        T_ref = gas * T_env
    # the torque is the one commanded (no current dynamics): front friction tops up
    # what regeneration of T_ref gives the axle
    Tbf, Tbr = friction_brakes(brake * p[C_TBMAX], p[C_FRONT], axle_torque(T_ref, wm, p[C_IG], p[C_ETA]))
    v[0], v[1], v[2] = T_ref, Tbf, Tbr


@njit(cache=True, inline="always")
def control_derivatives(t, x, u, p, dx):
    pass


def build_control(c: dict, mp: dict, tr: dict, *, wheel_radius: float, name: str = "controller") -> Subsystem:
    """The torque command from the resolved ``[motor_map]`` and ``[transmission]``
    sections and the checked map."""
    p = np.concatenate([[c["regen_cutoff_kmh"] / 3.6, c["brake_torque_max_Nm"], c["brake_front_share"],
                         wheel_radius, tr["ratio"], tr["efficiency"]], pack(mp)])
    return Subsystem(name=name, states=(), inputs=CTRL_INPUTS, outputs=CTRL_OUTPUTS, units=CTRL_UNITS, params=p,
                     x0=np.zeros(0), derivatives=control_derivatives, outputs_fn=control_outputs,
                     feedthrough=CTRL_INPUTS, atol=np.zeros(0))
