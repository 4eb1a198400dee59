"""FMI 2.0 for co-simulation: export evcosim subsystems as FMUs, import FMUs as units.

* :func:`evcosim.fmi.export.build_fmu`: the powertrain, the longitudinal car (or
  the driver) of a scenario as a co-simulation FMU with state get/set (model
  description and Python slave by PythonFMU); the FMU carries the evcosim source
  and loads in C and Python hosts that provide a Python with numpy, scipy, numba,
  scikit-sundae and pyyaml (:data:`evcosim.fmi.export.HOST_REQUIREMENTS`).
* :class:`evcosim.fmi.unit.FmuUnit`: any FMI 2.0 co-simulation FMU, through FMPy,
  as a unit of the weak-coupling protocol (:mod:`evcosim.coupling.weak.unit`).
* :mod:`evcosim.fmi.cosim`: co-simulation of FMUs and native units under the
  project's master (:mod:`evcosim.coupling.weak.master`) from a connection
  file, behind ``evcosim cosim``. Native subsystems (and the engine inside the
  exported FMUs) are :class:`evcosim.coupling.weak.native.NativeUnit`.

Nothing here is imported by ``import evcosim``; FMPy and PythonFMU are needed
only by these modules.
"""

#: integrator settings of an exported FMU's engine (and of native units standing in for one)
DEFAULT_METHOD = "cvode-bdf"
DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = 0.01   # multiplier of the subsystem's per-state absolute tolerance scales
#: subsystems that can be exported
ROLES = ("powertrain", "vehicle", "car", "driver")
