"""Multibody engine: 3D rigid multibody systems by a semi-recursive formulation.

Relative (joint) coordinates z on an open tree, recursive kinematics about the global
origin (Z_k = Z_parent + B_k ż_k, i.e. Z = T R_d ż), composite accumulation of inertias
and forces backward, loops closed by cut-joint constraints Φ(z) = 0, and the double
velocity transformation Z = T R_d R_z ż_i down to the independent velocities; the
state is y = [z; ż_i] (García de Jalón, Hidalgo & Callejo 2011; Hidalgo & García de
Jalón, J. Comput. Nonlinear Dynam. 10(3), 2015).

* :mod:`.model` the description (bodies, joints, cuts, couplings, driven coordinates,
  forces),
  validation and YAML/JSON files;
* :mod:`.compile` the description packed into flat tables (the parameter vector);
* :mod:`.kinematics` compiled forward sweeps, constraints, Jacobian, R_z;
* :mod:`.dynamics` compiled composite accumulation, reduced equations, the
  subsystem's ``derivatives`` and ``outputs``;
* :mod:`.system` :class:`MultibodySystem`: assembly, partition, projection, energy,
  reactions, the :class:`~evcosim.subsystem.Subsystem`;
* :mod:`.report` the model summary;
* :mod:`.examples` known-answer mechanisms (pendulums, top, four-bar, slider-crank,
  free body, chassis on springs, a car-like rig, geared flywheels, a differential) and
  a harmonic signal source with its derivatives.
"""

from .model import (Body, Coupling, Cut, Driven, Joint, JointForce, JointSpring, Model, MultibodyError,
                    Spring, UserForce, Wrench, load, save)
from .system import MultibodySystem

__all__ = ["Body", "Coupling", "Cut", "Driven", "Joint", "JointForce", "JointSpring", "Model",
           "MultibodyError", "MultibodySystem", "Spring", "UserForce", "Wrench", "load", "save"]
