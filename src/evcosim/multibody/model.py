"""Multibody model description: frozen data, validated, saved to and loaded from files.

A model is a tree of rigid **bodies** connected to their parents (or to the ground)
by **joints**, plus **cut constraints** that close kinematic loops, **driven**
(rheonomic) coordinates and **force elements**. The description holds numbers with
units only; the numeric workspace the compiled kernels fill lives elsewhere
(:mod:`evcosim.multibody.compile`, :class:`evcosim.multibody.system.MultibodySystem`).

Frames and units (SI throughout: m, kg, kg m^2, rad, N, N m, s):

* every body has its own frame; ``Body.com`` and ``Body.inertia`` (about the centre of
  mass) are written in it;
* a joint is located by ``point`` in the parent's frame and by ``child_point`` in the
  child's frame (the same physical point); axes are written in the parent's frame;
  at zero joint coordinates the child frame is parallel to the parent frame, rotated
  by ``orientation`` if one is given;
* the ground is the body named ``"ground"`` (global frame, ``gravity`` in it).

Joint types and their coordinates (names ``<joint>`` or ``<joint>.<suffix>``):

============  ====  ===========================================================
type          dof   coordinates
============  ====  ===========================================================
revolute      1     ``<j>``: rotation about ``axis`` through ``point`` [rad]
prismatic     1     ``<j>``: translation along ``axis`` [m]
cylindrical   2     ``<j>.s`` along ``axis`` [m], then ``<j>.phi`` about it [rad]
universal     2     ``<j>.phi1`` about ``axis``, ``<j>.phi2`` about ``axis2`` (carried
                    by the first rotation) [rad]
spherical     3     ``<j>.rot1..3``: intrinsic Euler angles of ``sequence``
                    (default ``"zyx"``: yaw, pitch, roll) about ``point`` [rad]
floating      6     ``<j>.x, .y, .z`` translations along the parent's axes [m], then
                    ``<j>.rot1..3`` as a spherical joint [rad]
fixed         0     none
============  ====  ===========================================================

Euler angles break where the sequence is singular: for a Tait-Bryan sequence
(``"zyx"``, three different axes) at a middle angle of +-pi/2, for a proper Euler
sequence (``"zxz"``, first axis repeated) at a middle angle of 0 or pi. Pick the
sequence so that the motion stays away from it (a car chassis: ``"zyx"``; a top
tilted from the vertical: ``"zxz"``).

Files: :func:`save` / :func:`load` write and read YAML (``.yaml``, ``.yml``) or JSON
(``.json``); the keys are the dataclass field names below (units as documented
here), force elements and cuts carry a ``type`` key. User force callbacks are Python
objects and cannot be saved.
"""

from __future__ import annotations

import json
import re
from dataclasses import MISSING, asdict, dataclass, fields
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import ModelError

GROUND = "ground"

JOINT_DOF = {"revolute": 1, "prismatic": 1, "cylindrical": 2, "universal": 2,
             "spherical": 3, "floating": 6, "fixed": 0}
JOINT_SUFFIXES = {"revolute": ("",), "prismatic": ("",), "cylindrical": (".s", ".phi"),
                  "universal": (".phi1", ".phi2"), "spherical": (".rot1", ".rot2", ".rot3"),
                  "floating": (".x", ".y", ".z", ".rot1", ".rot2", ".rot3"), "fixed": ()}


class MultibodyError(ModelError):
    """A multibody model that cannot be built or solved; names the body, joint or cut."""


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _array(value, what: str) -> np.ndarray:
    """``value`` (a number, or nested lists of numbers of a regular shape) as a float
    array of finite numbers; strings, booleans, mappings and ragged lists are refused."""
    def leaves_ok(v):
        if isinstance(v, np.ndarray):
            return v.dtype.kind in "iuf"
        if isinstance(v, (list, tuple)):
            return all(leaves_ok(x) for x in v)
        return _is_number(v)

    if not leaves_ok(value):
        raise MultibodyError(f"{what}: expected numbers, got {value!r}")
    try:
        a = np.asarray(value, dtype=float)
    except ValueError:
        raise MultibodyError(f"{what}: ragged rows, got {value!r}") from None
    if not np.all(np.isfinite(a)):
        raise MultibodyError(f"{what}: expected finite numbers, got {value!r}")
    return a


def _num(value, what: str, lo: float | None = None) -> float:
    """A finite number (>= ``lo`` if given)."""
    if not _is_number(value) or not np.isfinite(float(value)):
        raise MultibodyError(f"{what}: expected a finite number, got {value!r}")
    if lo is not None and float(value) < lo:
        raise MultibodyError(f"{what}: {value!r} must be >= {lo:g}")
    return float(value)


def _name(value, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise MultibodyError(f"{what}: expected a non-empty name, got {value!r}")
    return value


def _sequence(value, what: str, expected: str = "a list") -> tuple:
    """``value`` (a list or other iterable, not a string or mapping) as a tuple."""
    if isinstance(value, (str, dict)) or not hasattr(value, "__iter__"):
        raise MultibodyError(f"{what}: expected {expected}, got {value!r}")
    return tuple(value)


def _vec3(value, what: str) -> tuple[float, float, float]:
    a = _array(value, what).ravel()
    if a.size != 3:
        raise MultibodyError(f"{what}: expected 3 finite numbers, got {value!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


def _unit(value, what: str) -> tuple[float, float, float]:
    v = _vec3(value, what)
    n = float(np.linalg.norm(v))
    if n == 0.0:
        raise MultibodyError(f"{what}: zero axis")
    if abs(n - 1.0) > 1e-9:
        raise MultibodyError(f"{what}: axis {v} is not a unit vector (norm {n:.6g}); normalise it")
    return v


def _rotation(value, what: str):
    if value is None:
        return None
    R = _array(value, what)
    if R.shape != (3, 3):
        raise MultibodyError(f"{what}: expected a 3x3 rotation matrix")
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
        raise MultibodyError(f"{what}: not a proper rotation matrix (orthonormal, det +1)")
    return tuple(tuple(float(x) for x in row) for row in R)


def _inertia(value, what: str):
    a = _array(value, what)
    if a.size == 1:
        J = np.eye(3) * float(a)
    elif a.size == 3:
        J = np.diag(a.ravel())
    elif a.size == 6:  # Ixx Iyy Izz Ixy Ixz Iyz
        ixx, iyy, izz, ixy, ixz, iyz = a.ravel()
        J = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    elif a.shape == (3, 3):
        J = a
    else:
        raise MultibodyError(f"{what}: inertia must be 3 (diagonal), 6 (Ixx Iyy Izz Ixy Ixz Iyz) "
                             f"or 3x3 numbers, got shape {a.shape}")
    if not np.all(np.isfinite(J)) or np.abs(J - J.T).max() > 1e-12 * max(1.0, np.abs(J).max()):
        raise MultibodyError(f"{what}: inertia tensor must be finite and symmetric")
    ev = np.linalg.eigvalsh(J)
    tol = 1e-12 * max(1.0, ev.max())
    if ev.min() < -tol:
        raise MultibodyError(f"{what}: inertia tensor is not positive semi-definite (eigenvalues {ev})")
    if ev[0] + ev[1] < ev[2] - 1e-9 * max(1.0, ev[2]):
        raise MultibodyError(f"{what}: principal moments {ev} violate the triangle inequality")
    return tuple(tuple(float(x) for x in row) for row in J)


@dataclass(frozen=True)
class Body:
    """A rigid body.

    mass [kg]; com [m] centre of mass in the body frame; inertia [kg m^2] about the
    centre of mass in body axes (3 diagonal values, 6 values Ixx Iyy Izz Ixy Ixz Iyz,
    or 3x3); shape: optional visual description (free dict, never used by the dynamics).
    """

    name: str
    mass: float
    com: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0, 0.0, 0.0)
    shape: dict | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or self.name == GROUND:
            raise MultibodyError(f"body name {self.name!r} is empty or reserved")
        w = f"body {self.name!r}"
        object.__setattr__(self, "mass", _num(self.mass, f"{w} mass", lo=0.0))
        object.__setattr__(self, "com", _vec3(self.com, f"{w} com"))
        object.__setattr__(self, "inertia", _inertia(self.inertia, f"{w} inertia"))
        if self.shape is not None and not isinstance(self.shape, dict):
            raise MultibodyError(f"{w} shape: expected a mapping, got {self.shape!r}")


@dataclass(frozen=True)
class Joint:
    """Input joint of ``child`` from ``parent`` (a body name or ``"ground"``).

    point [m] in the parent frame, child_point [m] in the child frame; axis (unit, parent
    frame) for revolute/prismatic/cylindrical/universal; axis2 (unit) second axis of a
    universal joint; sequence: Euler sequence of spherical/floating joints (three of
    ``xyz``, no axis twice in a row); orientation: 3x3 rotation of the child frame
    relative to the parent frame at zero coordinates; q0 [m or rad]: initial
    coordinates (a guess where loops are closed), qd0 [m/s or rad/s]: initial speeds.
    """

    name: str
    type: str
    parent: str
    child: str
    point: tuple = (0.0, 0.0, 0.0)
    child_point: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (0.0, 0.0, 1.0)
    axis2: tuple | None = None
    sequence: str = "zyx"
    orientation: tuple | None = None
    q0: tuple = ()
    qd0: tuple = ()

    def __post_init__(self):
        w = f"joint {_name(self.name, 'joint name')!r}"
        if not isinstance(self.type, str) or self.type not in JOINT_DOF:
            raise MultibodyError(f"{w}: unknown type {self.type!r}; allowed {sorted(JOINT_DOF)}")
        _name(self.parent, f"{w} parent")
        _name(self.child, f"{w} child")
        object.__setattr__(self, "point", _vec3(self.point, f"{w} point"))
        object.__setattr__(self, "child_point", _vec3(self.child_point, f"{w} child_point"))
        if self.type in ("revolute", "prismatic", "cylindrical", "universal"):
            object.__setattr__(self, "axis", _unit(self.axis, f"{w} axis"))
        else:
            object.__setattr__(self, "axis", _vec3(self.axis, f"{w} axis"))
        if self.type == "universal":
            if self.axis2 is None:
                raise MultibodyError(f"{w}: a universal joint needs axis2")
            a2 = _unit(self.axis2, f"{w} axis2")
            if np.linalg.norm(np.cross(self.axis, a2)) < 1e-6:
                raise MultibodyError(f"{w}: axis and axis2 are parallel")
            object.__setattr__(self, "axis2", a2)
        if self.type in ("spherical", "floating"):
            s = self.sequence
            if not isinstance(s, str) or len(s) != 3 or any(c not in "xyz" for c in s) or s[0] == s[1] or s[1] == s[2]:
                raise MultibodyError(f"{w}: Euler sequence {s!r} must be three of x,y,z "
                                     "with no axis twice in a row")
        object.__setattr__(self, "orientation", _rotation(self.orientation, f"{w} orientation"))
        n = JOINT_DOF[self.type]
        for key in ("q0", "qd0"):
            arr = _array(getattr(self, key), f"{w} {key}")
            if arr.ndim > 1:
                raise MultibodyError(f"{w} {key}: expected a list of numbers, got {getattr(self, key)!r}")
            val = tuple(float(x) for x in np.atleast_1d(arr))
            if val and len(val) != n:
                raise MultibodyError(f"{w}: {key} has {len(val)} values, the joint has {n} coordinates")
            object.__setattr__(self, key, val or (0.0,) * n)

    @property
    def coordinates(self) -> tuple[str, ...]:
        return tuple(self.name + s for s in JOINT_SUFFIXES[self.type])


@dataclass(frozen=True)
class Driven:
    """A rheonomic coordinate: ``coordinate`` follows a given function of time, or the
    subsystem's inputs.

    kind "constant": value [m or rad]; "table": piecewise linear through (t [s],
    values); "spline": C2 cubic spline through (t, values), held at the end values
    with zero slope beyond; "harmonic": offset + amplitude sin(2 pi frequency_hz t + phase);
    "input": value, rate and acceleration are the three subsystem inputs ``<input>``
    [m or rad], ``<input>_rate`` [m/s or rad/s] and ``<input>_acc`` [m/s^2 or rad/s^2]
    (``input`` defaults to the coordinate's name), set each evaluation by another
    subsystem (a driver's steering signal and its derivatives); they must be
    consistent (the rate the derivative of the value), as the engine integrates the
    rate and projects onto the value. output_force: the generalised force that imposes
    the motion [N or N m] becomes the subsystem output ``drive[<coordinate>]``.
    """

    coordinate: str
    kind: str = "constant"
    value: float = 0.0
    t: tuple = ()
    values: tuple = ()
    offset: float = 0.0
    amplitude: float = 0.0
    frequency_hz: float = 0.0
    phase: float = 0.0
    input: str | None = None
    output_force: bool = False

    KINDS = ("constant", "table", "spline", "harmonic", "input")

    def __post_init__(self):
        w = f"driven coordinate {_name(self.coordinate, 'driven coordinate')!r}"
        if not isinstance(self.kind, str) or self.kind not in self.KINDS:
            raise MultibodyError(f"{w}: unknown kind {self.kind!r}; allowed {', '.join(self.KINDS)}")
        for key in ("value", "offset", "amplitude", "frequency_hz", "phase"):
            object.__setattr__(self, key, _num(getattr(self, key), f"{w} {key}"))
        if self.kind in ("table", "spline"):
            t = _array(self.t, f"{w} t").ravel()
            v = _array(self.values, f"{w} values").ravel()
            if t.size < 2 or t.size != v.size:
                raise MultibodyError(f"{w}: t and values must have the same length >= 2")
            if np.any(np.diff(t) <= 0):
                raise MultibodyError(f"{w}: table times must be strictly increasing")
            object.__setattr__(self, "t", tuple(map(float, t)))
            object.__setattr__(self, "values", tuple(map(float, v)))
        if self.input is not None:
            _name(self.input, f"{w} input")
            if self.kind != "input":
                raise MultibodyError(f"{w} input: only for kind 'input', got kind {self.kind!r}")
        if not isinstance(self.output_force, (bool, np.bool_)):
            raise MultibodyError(f"{w} output_force: expected true or false, got {self.output_force!r}")
        object.__setattr__(self, "output_force", bool(self.output_force))

    @property
    def inputs(self) -> tuple[str, ...]:
        """The subsystem inputs of an input-driven coordinate (value, rate, acceleration)."""
        if self.kind != "input":
            return ()
        base = self.input or self.coordinate
        return (base, f"{base}_rate", f"{base}_acc")


@dataclass(frozen=True)
class Coupling:
    """A linear coupling of joint coordinates (gears, differentials):
    sum_i coefficients[i] * q[coordinates[i]] = constant [m or rad], hence
    sum_i c_i qd_i = 0. A gear q_b = ratio q_a is ``Coupling.gear(name, a, b, ratio)``
    (coefficients (ratio, -1)); an open differential with the carrier on coordinate
    ``c``, (q_l + q_r) / 2 = q_c, is coordinates (l, r, c), coefficients (1, 1, -2).
    The constraint force on coordinate i is -c_i lambda (one multiplier): ideal, no work.
    """

    name: str
    coordinates: tuple
    coefficients: tuple
    constant: float = 0.0

    def __post_init__(self):
        w = f"coupling {_name(self.name, 'coupling name')!r}"
        cs = _sequence(self.coordinates, f"{w} coordinates", "a list of coordinate names")
        for c in cs:
            _name(c, f"{w} coordinates")
        if len(cs) < 2:
            raise MultibodyError(f"{w} coordinates: a coupling needs at least 2 coordinates, got {list(cs)} "
                                 "(fix a single coordinate with a constant driven coordinate)")
        if len(set(cs)) != len(cs):
            raise MultibodyError(f"{w} coordinates: a coordinate appears twice in {list(cs)}")
        a = _array(self.coefficients, f"{w} coefficients")
        if a.ndim != 1 or a.size != len(cs):
            raise MultibodyError(f"{w} coefficients: expected {len(cs)} numbers (one per coordinate), "
                                 f"got {self.coefficients!r}")
        if np.any(a == 0.0):
            raise MultibodyError(f"{w} coefficients: zero coefficient in {list(a)}; leave that coordinate out")
        object.__setattr__(self, "coordinates", cs)
        object.__setattr__(self, "coefficients", tuple(map(float, a)))
        object.__setattr__(self, "constant", _num(self.constant, f"{w} constant"))

    @classmethod
    def gear(cls, name: str, a: str, b: str, ratio: float, constant: float = 0.0) -> "Coupling":
        """q_b = ratio * q_a + constant (a gear pair or belt; ratio < 0 reverses)."""
        r = _num(ratio, f"coupling {name!r} ratio")
        if r == 0.0:
            raise MultibodyError(f"coupling {name!r} ratio: must be non-zero")
        return cls(name, (a, b), (r, -1.0), -constant)


@dataclass(frozen=True)
class Spring:
    """Point-to-point spring-damper between ``point_a`` on ``body_a`` and ``point_b`` on
    ``body_b`` (body frames; either body may be ``"ground"``).

    Tension T = preload + k (L - free_length) + c dL/dt [N], or, when tables are given,
    T = preload + F(L - free_length) from ``force_table`` ((deflection [m]...), (force [N]...),
    linear, extrapolated with the end slopes) and/or + D(dL/dt) from ``damping_table``
    ((speed [m/s]...), (force [N]...)) in place of c dL/dt. Positive T pulls the points together.
    """

    name: str
    body_a: str
    point_a: tuple
    body_b: str
    point_b: tuple
    stiffness: float = 0.0
    damping: float = 0.0
    free_length: float = 0.0
    preload: float = 0.0
    force_table: tuple | None = None
    damping_table: tuple | None = None

    def __post_init__(self):
        w = f"spring {_name(self.name, 'spring name')!r}"
        _name(self.body_a, f"{w} body_a")
        _name(self.body_b, f"{w} body_b")
        object.__setattr__(self, "point_a", _vec3(self.point_a, f"{w} point_a"))
        object.__setattr__(self, "point_b", _vec3(self.point_b, f"{w} point_b"))
        for key in ("stiffness", "damping", "free_length"):
            object.__setattr__(self, key, _num(getattr(self, key), f"{w} {key}", lo=0.0))
        object.__setattr__(self, "preload", _num(self.preload, f"{w} preload"))
        for key in ("force_table", "damping_table"):
            tab = getattr(self, key)
            if tab is not None:
                if not isinstance(tab, (list, tuple)) or len(tab) != 2:
                    raise MultibodyError(f"{w} {key}: expected two rows (x values, force values), got {tab!r}")
                x, y = (_array(c, f"{w} {key}").ravel() for c in tab)
                if x.size < 2 or x.size != y.size or np.any(np.diff(x) <= 0):
                    raise MultibodyError(f"{w} {key}: needs two equal-length rows, the first "
                                         "strictly increasing, at least 2 points")
                object.__setattr__(self, key, (tuple(map(float, x)), tuple(map(float, y))))


@dataclass(frozen=True)
class JointSpring:
    """Spring-damper on one joint coordinate (rotational on a revolute coordinate [N m/rad,
    N m s/rad], linear on a prismatic one [N/m, N s/m]): Q = -k (q - q_free) - c qd."""

    name: str
    coordinate: str
    stiffness: float = 0.0
    damping: float = 0.0
    q_free: float = 0.0

    def __post_init__(self):
        w = f"joint spring {_name(self.name, 'joint spring name')!r}"
        _name(self.coordinate, f"{w} coordinate")
        for key in ("stiffness", "damping"):
            object.__setattr__(self, key, _num(getattr(self, key), f"{w} {key}", lo=0.0))
        object.__setattr__(self, "q_free", _num(self.q_free, f"{w} q_free"))


@dataclass(frozen=True)
class JointForce:
    """Externally applied force/torque on one coordinate [N or N m]; the subsystem input
    named ``name`` (set each evaluation by another subsystem, e.g. the powertrain)."""

    name: str
    coordinate: str

    def __post_init__(self):
        _name(self.coordinate, f"joint force {_name(self.name, 'joint force name')!r} coordinate")


@dataclass(frozen=True)
class Wrench:
    """Externally applied force and moment on ``body`` at ``point`` (body frame): six
    subsystem inputs ``<name>.fx .fy .fz`` [N] and ``<name>.mx .my .mz`` [N m], in global
    axes (``frame="global"``) or body axes (``frame="body"``). Tyre forces enter here."""

    name: str
    body: str
    point: tuple = (0.0, 0.0, 0.0)
    frame: str = "global"

    def __post_init__(self):
        _name(self.body, f"wrench {_name(self.name, 'wrench name')!r} body")
        object.__setattr__(self, "point", _vec3(self.point, f"wrench {self.name!r} point"))
        if not isinstance(self.frame, str) or self.frame not in ("global", "body"):
            raise MultibodyError(f"wrench {self.name!r}: frame must be 'global' or 'body'")

    @property
    def inputs(self) -> tuple[str, ...]:
        return tuple(f"{self.name}.{c}" for c in ("fx", "fy", "fz", "mx", "my", "mz"))


@dataclass(frozen=True)
class UserForce:
    """Python callback ``func(t, position, rotation, velocity, omega) -> (force, moment)``
    on ``body``: body origin position (3,), rotation (3, 3), origin velocity (3,) and angular
    velocity (3,) in global axes; returns force (3,) at the body origin and moment (3,)
    in global axes. Evaluated only by the Python right-hand side
    (:meth:`MultibodySystem.python_rhs`): it is outside the compiled path."""

    name: str
    body: str
    func: Callable

    def __post_init__(self):
        w = f"user force {_name(self.name, 'user force name')!r}"
        _name(self.body, f"{w} body")
        if not callable(self.func):
            raise MultibodyError(f"{w} func: expected a callable, got {self.func!r}")


@dataclass(frozen=True)
class Cut:
    """Cut-joint constraint closing a loop between ``body_a`` and ``body_b``.

    type "spherical": point_a coincides with point_b (3 equations);
    "revolute": the points coincide and axis_a stays parallel to axis_b (5 equations);
    "distance": |point_a - point_b| = length [m] (a rod, 1 equation).
    Points and axes in the respective body frames; either body may be ``"ground"``.
    """

    name: str
    type: str
    body_a: str
    point_a: tuple
    body_b: str
    point_b: tuple
    axis_a: tuple = (0.0, 0.0, 1.0)
    axis_b: tuple = (0.0, 0.0, 1.0)
    length: float = 0.0

    N_EQ = {"spherical": 3, "revolute": 5, "distance": 1}

    def __post_init__(self):
        w = f"cut {_name(self.name, 'cut name')!r}"
        _name(self.body_a, f"{w} body_a")
        _name(self.body_b, f"{w} body_b")
        if not isinstance(self.type, str) or self.type not in self.N_EQ:
            raise MultibodyError(f"{w}: unknown type {self.type!r}; allowed {sorted(self.N_EQ)}")
        object.__setattr__(self, "point_a", _vec3(self.point_a, f"{w} point_a"))
        object.__setattr__(self, "point_b", _vec3(self.point_b, f"{w} point_b"))
        conv = _unit if self.type == "revolute" else _vec3
        object.__setattr__(self, "axis_a", conv(self.axis_a, f"{w} axis_a"))
        object.__setattr__(self, "axis_b", conv(self.axis_b, f"{w} axis_b"))
        object.__setattr__(self, "length", _num(self.length, f"{w} length", lo=0.0))
        if self.type == "distance" and not (float(self.length) > 0):
            raise MultibodyError(f"{w}: a distance rod needs length > 0")
        if self.body_a == self.body_b:
            raise MultibodyError(f"{w}: body_a and body_b are the same body {self.body_a!r}")

    @property
    def n_eq(self) -> int:
        return self.N_EQ[self.type]


FORCE_TYPES = {"spring": Spring, "joint_spring": JointSpring, "joint_force": JointForce,
               "wrench": Wrench, "user": UserForce}
_FORCE_NAME = {v: k for k, v in FORCE_TYPES.items()}


@dataclass(frozen=True)
class Model:
    """A complete multibody description.

    gravity [m/s^2] in global axes; output_bodies: bodies whose pose and velocity are
    subsystem outputs; output_coordinates: coordinates whose position and speed are
    outputs (None: all); independent: preferred independent coordinates (the LU with
    full pivoting is restricted to the others as long as that is possible);
    couplings: linear constraints between joint coordinates (:class:`Coupling`).
    """

    name: str
    bodies: tuple
    joints: tuple
    cuts: tuple = ()
    forces: tuple = ()
    driven: tuple = ()
    gravity: tuple = (0.0, 0.0, -9.81)
    output_bodies: tuple = ()
    output_coordinates: tuple | None = None
    independent: tuple = ()
    couplings: tuple = ()

    def __post_init__(self):
        w = f"model {self.name!r}"
        if not isinstance(self.name, str):
            raise MultibodyError(f"model name: expected a string, got {self.name!r}")
        for key in ("bodies", "joints", "cuts", "forces", "driven", "output_bodies", "independent",
                    "couplings"):
            object.__setattr__(self, key, _sequence(getattr(self, key), f"{w} {key}"))
        for key in ("output_bodies", "independent"):
            for n in getattr(self, key):
                _name(n, f"{w} {key}")
        if self.output_coordinates is not None:
            object.__setattr__(self, "output_coordinates",
                               _sequence(self.output_coordinates, f"{w} output_coordinates"))
            for n in self.output_coordinates:
                _name(n, f"{w} output_coordinates")
        object.__setattr__(self, "gravity", _vec3(self.gravity, "gravity"))
        self.validate()

    # --- look-ups --------------------------------------------------------------
    @property
    def body_names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bodies)

    @property
    def coordinates(self) -> tuple[str, ...]:
        """Coordinate names in joint order (the order of the tree's z after compilation
        may differ: see :attr:`CompiledModel.coordinates`)."""
        return tuple(c for j in self.joints for c in j.coordinates)

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise MultibodyError(f"model {self.name!r}: no body {name!r}")

    def joint_of(self, body: str) -> Joint:
        for j in self.joints:
            if j.child == body:
                return j
        raise MultibodyError(f"model {self.name!r}: body {body!r} has no input joint")

    # --- validation ------------------------------------------------------------
    def validate(self) -> None:
        """Raise :class:`MultibodyError` naming the offending item."""
        w = f"model {self.name!r}"
        names = [b.name for b in self.bodies]
        for b in self.bodies:
            if not isinstance(b, Body):
                raise MultibodyError(f"{w}: bodies must be Body, got {type(b).__name__}")
            if names.count(b.name) > 1:
                raise MultibodyError(f"{w}: body name {b.name!r} used twice")
        known = set(names) | {GROUND}
        jnames = [j.name for j in self.joints]
        inp: dict[str, Joint] = {}
        for j in self.joints:
            if not isinstance(j, Joint):
                raise MultibodyError(f"{w}: joints must be Joint, got {type(j).__name__}")
            if jnames.count(j.name) > 1:
                raise MultibodyError(f"{w}: joint name {j.name!r} used twice")
            if j.parent not in known:
                raise MultibodyError(f"{w}: joint {j.name!r}: unknown parent {j.parent!r}")
            if j.child not in known or j.child == GROUND:
                raise MultibodyError(f"{w}: joint {j.name!r}: unknown child {j.child!r}")
            if j.parent == j.child:
                raise MultibodyError(f"{w}: joint {j.name!r} connects body {j.child!r} to itself")
            if j.child in inp:
                raise MultibodyError(
                    f"{w}: body {j.child!r} has two input joints ({inp[j.child].name!r} and "
                    f"{j.name!r}): this closes a loop without a cut; replace one of them by a Cut")
            inp[j.child] = j
        for b in self.bodies:
            if b.name not in inp:
                raise MultibodyError(f"{w}: body {b.name!r} has no input joint (not connected to the tree)")
        for b in self.bodies:  # every chain must reach the ground
            seen, cur = [], b.name
            while cur != GROUND:
                if cur in seen:
                    loop = " -> ".join(seen[seen.index(cur):] + [cur])
                    raise MultibodyError(f"{w}: joints form a loop without a cut ({loop}) "
                                         "that never reaches the ground; replace one joint by a Cut")
                seen.append(cur)
                cur = inp[cur].parent
        children = {n: [] for n in known}
        for j in self.joints:
            children[j.parent].append(j.child)
        for b in self.bodies:  # singular inertia of free bodies
            j = inp[b.name]
            rot = j.type in ("revolute", "cylindrical", "universal", "spherical", "floating")
            J = np.asarray(b.inertia)
            if j.type == "floating" and b.mass <= 0:
                raise MultibodyError(f"{w}: body {b.name!r} is free (floating joint {j.name!r}) "
                                     "but has zero mass")
            if not children[b.name] and JOINT_DOF[j.type] > 0:
                if b.mass <= 0 and not rot:
                    raise MultibodyError(f"{w}: body {b.name!r} ends a chain with zero mass "
                                         f"on {j.type} joint {j.name!r}: singular mass matrix")
                if rot and b.mass <= 0 and np.abs(J).max() == 0:
                    raise MultibodyError(f"{w}: body {b.name!r} ends a chain with zero mass and "
                                         f"inertia on {j.type} joint {j.name!r}: singular mass matrix")
        coords = self.coordinates
        cset = set(coords)
        cnames = [c.name for c in self.cuts]
        for c in self.cuts:
            if not isinstance(c, Cut):
                raise MultibodyError(f"{w}: cuts must be Cut, got {type(c).__name__}")
            if cnames.count(c.name) > 1:
                raise MultibodyError(f"{w}: cut name {c.name!r} used twice")
            for bn in (c.body_a, c.body_b):
                if bn not in known:
                    raise MultibodyError(f"{w}: cut {c.name!r}: unknown body {bn!r}")
        dn = []
        for d in self.driven:
            if d.coordinate not in cset:
                raise MultibodyError(f"{w}: driven coordinate {d.coordinate!r} is not a joint "
                                     f"coordinate; coordinates are {coords}")
            if d.coordinate in dn:
                raise MultibodyError(f"{w}: coordinate {d.coordinate!r} is driven twice")
            dn.append(d.coordinate)
        kn = []
        for k in self.couplings:
            if not isinstance(k, Coupling):
                raise MultibodyError(f"{w}: couplings must be Coupling, got {type(k).__name__}")
            if k.name in kn or k.name in cnames:
                raise MultibodyError(f"{w}: coupling name {k.name!r} used twice")
            kn.append(k.name)
            for cn in k.coordinates:
                if cn not in cset:
                    raise MultibodyError(f"{w}: coupling {k.name!r} coordinates: {cn!r} is not a joint "
                                         f"coordinate; coordinates are {coords}")
            if all(cn in dn for cn in k.coordinates):
                raise MultibodyError(f"{w}: coupling {k.name!r} coordinates: all of {list(k.coordinates)} "
                                     "are driven; the coupling would conflict with their drives")
        fnames = []
        for f in self.forces:
            if type(f) not in _FORCE_NAME:
                raise MultibodyError(f"{w}: unknown force element {f!r}")
            if f.name in fnames:
                raise MultibodyError(f"{w}: force element name {f.name!r} used twice")
            fnames.append(f.name)
            for key in ("body", "body_a", "body_b"):
                bn = getattr(f, key, None)
                if bn is not None and bn not in known:
                    raise MultibodyError(f"{w}: force {f.name!r}: unknown body {bn!r}")
            if isinstance(f, (Wrench, UserForce)) and f.body == GROUND:
                raise MultibodyError(f"{w}: force {f.name!r} acts on the ground")
            cn = getattr(f, "coordinate", None)
            if cn is not None and cn not in cset:
                raise MultibodyError(f"{w}: force {f.name!r}: unknown coordinate {cn!r}")
            if isinstance(f, JointForce) and cn in dn:
                raise MultibodyError(f"{w}: force {f.name!r} acts on driven coordinate {cn!r}")
        seen_inputs = {}
        for f in self.forces:
            for n in ((f.name,) if isinstance(f, JointForce) else f.inputs if isinstance(f, Wrench) else ()):
                seen_inputs[n] = f"force {f.name!r}"
        for d in self.driven:
            for n in d.inputs:
                if n in seen_inputs:
                    raise MultibodyError(f"{w}: driven coordinate {d.coordinate!r} input: input name {n!r} "
                                         f"is already used by {seen_inputs[n]}")
                seen_inputs[n] = f"driven coordinate {d.coordinate!r}"
        for bn in self.output_bodies:
            if bn not in names:
                raise MultibodyError(f"{w}: output body {bn!r} is not a body")
        for cn in (self.output_coordinates or ()):
            if cn not in cset:
                raise MultibodyError(f"{w}: output coordinate {cn!r} is not a coordinate")
        for cn in self.independent:
            if cn not in cset:
                raise MultibodyError(f"{w}: independent coordinate {cn!r} is not a coordinate")
            if cn in dn:
                raise MultibodyError(f"{w}: coordinate {cn!r} is driven and cannot be independent")

    # --- io ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain dict (lists and numbers) in the file schema."""
        def clean(obj):
            d = asdict(obj)
            return {k: _plain(v) for k, v in d.items()}
        out = {"name": self.name, "gravity": list(self.gravity),
               "bodies": [clean(b) for b in self.bodies],
               "joints": [clean(j) for j in self.joints],
               "cuts": [clean(c) for c in self.cuts],
               "driven": [clean(d) for d in self.driven], "forces": []}
        for f in self.forces:
            if isinstance(f, UserForce):
                raise MultibodyError(f"model {self.name!r}: user force {f.name!r} is a Python "
                                     "callback and cannot be saved to a file")
            out["forces"].append({"type": _FORCE_NAME[type(f)], **clean(f)})
        out["output_bodies"] = list(self.output_bodies)
        out["output_coordinates"] = None if self.output_coordinates is None else list(self.output_coordinates)
        out["independent"] = list(self.independent)
        if self.couplings:
            out["couplings"] = [clean(k) for k in self.couplings]
        return out

    @classmethod
    def from_dict(cls, d: dict, source: str | None = None) -> "Model":
        """A model from the file schema; errors name ``source`` (with the line of the
        item when ``d`` comes from :func:`load`), the item and the key."""
        where = f"{source}: " if source else ""
        if not isinstance(d, dict):
            raise MultibodyError(f"{where}a model file must hold a mapping")

        def at(item, msg=""):
            """The file and line of ``item``, or of its key that ``msg`` names first."""
            line = getattr(item, "line", None)
            m = re.match(r"[\w ]*'[^']*':? (\w+)", msg)
            if m and m.group(1) in getattr(item, "key_lines", {}):
                line = item.key_lines[m.group(1)]
            return f"{source}:{line}: " if source and line else where

        def items(key):
            v = d.get(key)
            if v is None:
                return []
            if not isinstance(v, list):
                raise MultibodyError(f"{at(d)}{key}: expected a list of mappings, got {v!r}")
            return v

        def make(kls, item, what, i):
            if not isinstance(item, dict):
                raise MultibodyError(f"{at(d)}{what} #{i + 1}: expected a mapping, got {item!r}")
            label = f"{what} {item.get('name', item.get('coordinate', f'#{i + 1}'))!r}"
            allowed = {f.name for f in fields(kls)}
            bad = set(item) - allowed
            if bad:
                raise MultibodyError(f"{at(item)}{label}: unknown keys {sorted(bad)}; allowed {sorted(allowed)}")
            missing = [f.name for f in fields(kls) if f.name not in item
                       and f.default is MISSING and f.default_factory is MISSING]
            if missing:
                raise MultibodyError(f"{at(item)}{label}: missing keys {missing}")
            try:
                return kls(**item)
            except MultibodyError as e:
                raise MultibodyError(f"{at(item, str(e))}{e}") from None

        extra = set(d) - {"name", "gravity", "bodies", "joints", "cuts", "driven", "forces",
                          "output_bodies", "output_coordinates", "independent", "couplings"}
        if extra:
            raise MultibodyError(f"{where}unknown model keys {sorted(extra)}")
        forces = []
        for i, f in enumerate(items("forces")):
            if not isinstance(f, dict):
                raise MultibodyError(f"{at(d)}force #{i + 1}: expected a mapping with a type key, got {f!r}")
            kind = f.get("type")
            if not isinstance(kind, str) or kind not in FORCE_TYPES or kind == "user":
                raise MultibodyError(f"{at(f)}force {f.get('name', f'#{i + 1}')!r}: type {kind!r}; allowed "
                                     f"{sorted(k for k in FORCE_TYPES if k != 'user')}")
            g = type(f)((k, v) for k, v in f.items() if k != "type")
            g.__dict__.update(getattr(f, "__dict__", {}))
            forces.append(make(FORCE_TYPES[kind], g, "force", i))
        try:
            return cls(name=d.get("name", "model"),
                       bodies=[make(Body, b, "body", i) for i, b in enumerate(items("bodies"))],
                       joints=[make(Joint, j, "joint", i) for i, j in enumerate(items("joints"))],
                       cuts=[make(Cut, c, "cut", i) for i, c in enumerate(items("cuts"))],
                       driven=[make(Driven, x, "driven", i) for i, x in enumerate(items("driven"))],
                       forces=forces, gravity=d.get("gravity", (0.0, 0.0, -9.81)),
                       output_bodies=d.get("output_bodies") or (),
                       output_coordinates=d.get("output_coordinates"),
                       independent=d.get("independent") or (),
                       couplings=[make(Coupling, k, "coupling", i) for i, k in enumerate(items("couplings"))])
        except MultibodyError as e:
            if source and not str(e).startswith(source):
                # a check across items (Model.validate) names the item: give its line
                m = re.search(r"(coupling|driven coordinate) '([^']*)':? ?(\w*)", str(e))
                if m:
                    lst, field = {"coupling": ("couplings", "name"),
                                  "driven coordinate": ("driven", "coordinate")}[m.group(1)]
                    for item in d.get(lst) or []:
                        if isinstance(item, dict) and item.get(field) == m.group(2):
                            raise MultibodyError(f"{at(item, f'x {m.group(2)!r} {m.group(3)}')}{e}") from None
                raise MultibodyError(f"{where}{e}") from None
            raise


def _plain(v):
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def save(model: Model, path) -> None:
    """Write ``model`` to ``path`` as YAML (.yaml/.yml) or JSON (.json)."""
    path = Path(path)
    d = model.to_dict()
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml
        path.write_text(yaml.safe_dump(d, sort_keys=False, default_flow_style=None))
    elif path.suffix.lower() == ".json":
        path.write_text(json.dumps(d, indent=2))
    else:
        raise MultibodyError(f"{path}: unknown model file type (use .yaml, .yml or .json)")


class _Mapping(dict):
    """A mapping read from a model file, with the 1-based ``line`` it starts on and
    the line of each key (``key_lines``)."""

    line = None
    key_lines: dict = {}


def _yaml_loader():
    """A safe YAML loader that refuses duplicate keys (as TOML does) and records the
    line of every mapping."""
    import yaml

    class Loader(yaml.SafeLoader):
        def construct_mapping(self, node, deep=False):
            seen = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    continue      # an unhashable key: the base class reports it
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (first on line {seen[key]})", key_node.start_mark)
                seen[key] = key_node.start_mark.line + 1
            return super().construct_mapping(node, deep=deep)

    def mapping(loader, node):
        data = _Mapping()
        data.line = node.start_mark.line + 1
        data.key_lines = {k.value: k.start_mark.line + 1 for k, _ in node.value if isinstance(k.value, str)}
        yield data
        data.update(loader.construct_mapping(node))

    Loader.add_constructor("tag:yaml.org,2002:map", mapping)
    return Loader


def _yaml_error(e) -> tuple[str, int | None]:
    """What a ``yaml.YAMLError`` says went wrong, and its 1-based line (None if unknown)."""
    mark = getattr(e, "problem_mark", None)
    what = " ".join(str(x) for x in (getattr(e, "context", None), getattr(e, "problem", None)) if x) \
        or str(e).splitlines()[0]
    return what, (mark.line + 1 if mark is not None else None)


def _json_mapping(pairs):
    out = _Mapping()
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def load(path) -> Model:
    """Read a model written by :func:`save` (or by hand in the same schema).

    The file must be UTF-8; a duplicated key, a wrong type or a value out of range is
    one :class:`MultibodyError` naming the file (and line), the item and the key."""
    from ..errors import ConfigError
    from ..textfile import read_text
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".yaml", ".yml", ".json"):
        raise MultibodyError(f"{path}: unknown model file type (use .yaml, .yml or .json)")
    try:
        text = read_text(path)
    except ConfigError as e:
        raise MultibodyError(str(e)) from None
    if suffix in (".yaml", ".yml"):
        import yaml
        try:
            d = yaml.load(text, Loader=_yaml_loader())
        except yaml.YAMLError as e:
            what, line = _yaml_error(e)
            line = f":{line}" if line is not None else ""
            raise MultibodyError(f"{path}{line}: not valid YAML: {what}") from None
    else:
        try:
            d = json.loads(text, object_pairs_hook=_json_mapping)
        except json.JSONDecodeError as e:
            raise MultibodyError(f"{path}:{e.lineno}: not valid JSON: {e.msg}") from None
        except ValueError as e:
            raise MultibodyError(f"{path}: not valid JSON: {e}") from None
    return Model.from_dict(d, source=str(path))
