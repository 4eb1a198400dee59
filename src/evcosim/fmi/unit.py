"""An FMI 2.0 co-simulation FMU as a co-simulation unit, through FMPy.

:class:`FmuUnit` implements the unit protocol of the weak-coupling master
(:mod:`evcosim.coupling.weak.unit`) for any FMI 2.0 co-simulation FMU, so an
external FMU can replace an evcosim subsystem:

* ``setup(t0)``: instantiate (once), ``fmi2SetupExperiment(t0)``, start values
  given to the constructor, enter/exit initialisation mode; a second ``setup``
  resets the FMU first;
* ``set_inputs(T, coeffs)``: ``fmi2SetReal`` of the constant term, and, when the
  FMU declares ``canInterpolateInputs`` (and ``maxOutputDerivativeOrder``), the
  derivatives ``j! c_ij`` through ``fmi2SetRealInputDerivatives``;
* ``do_step(T, H)``: ``fmi2DoStep(T, H, noSetFMUStatePriorToCurrentPoint)``;
  a status other than OK/warning sets ``failed`` (the reason, with the FMU's
  last log message), which ends the master's run with its partial results;
* ``get_outputs()``: ``fmi2GetReal`` of the outputs;
* ``get_state()`` / ``set_state()``: ``fmi2GetFMUstate`` / ``fmi2SetFMUstate``
  when the FMU declares ``canGetAndSetFMUstate`` (``can_rollback``); saved
  states are freed with the unit.

``max_input_order`` is 0 (constant inputs over a step) unless the FMU declares
``canInterpolateInputs``. ``feedthrough`` comes from the model structure: the
output's ``dependencies`` when given, otherwise (the FMI default) every input.
Only Real inputs and outputs take part in the coupling.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from ..errors import ModelError


def _one_line(text) -> str:
    return " ".join(str(text).split())


def read_description(path):
    """The model description of the FMU at ``path``, checked as
    :func:`fmpy.validation.validate_fmu` checks it (the schema, variable names,
    model structure, start values, units).

    Raises :class:`~evcosim.errors.ModelError` with a one-line reason for a file
    that is not a zip archive, an archive without ``modelDescription.xml`` (an
    empty zip among them), XML that does not parse and a description that does
    not validate (the first problem, and how many more)."""
    import zipfile
    from fmpy import read_model_description
    from fmpy.model_description import ValidationError
    if not zipfile.is_zipfile(path):
        raise ModelError("not an FMU: the file is not a zip archive")
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    if "modelDescription.xml" not in names:
        raise ModelError("not an FMU: " + ("the zip archive is empty" if not names else
                                            "the archive has no modelDescription.xml"))
    problems = []
    try:
        md = read_model_description(str(path), validate=True, validate_variable_names=True,
                                    validate_model_structure=True)
    except ValidationError as exc:
        problems = list(exc.problems) or [str(exc)]
    except Exception as exc:       # lxml's syntax errors, missing attributes: not a description
        raise ModelError(f"modelDescription.xml cannot be read: {_one_line(exc)}") from None
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise ModelError(f"modelDescription.xml does not validate: {_one_line(problems[0])}{more}")
    return md


class FmuUnit:
    """A co-simulation FMU (FMI 2.0) driven through FMPy."""

    def __init__(self, path, name: str | None = None, start_values: dict | None = None,
                 inputs=None, outputs=None):
        self.path = Path(path)
        if not self.path.exists():
            raise ModelError(f"no FMU file {str(self.path)!r}")
        md = read_description(self.path)
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise ModelError(f"{self.path.name}: FMI {md.fmiVersion} "
                             f"{'co-simulation' if md.coSimulation else 'model exchange only'}; "
                             "an FMI 2.0 co-simulation FMU is needed")
        self.model_description = md
        self.name = name or md.modelName
        cs = md.coSimulation
        by_name = {v.name: v for v in md.modelVariables}
        real_in = [v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        real_out = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.inputs = tuple(inputs) if inputs is not None else tuple(real_in)
        self.outputs = tuple(outputs) if outputs is not None else tuple(real_out)
        for n in (*self.inputs, *self.outputs):
            if n not in by_name:
                raise ModelError(f"{self.path.name}: no variable {n!r}")
        self._vr_in = [by_name[n].valueReference for n in self.inputs]
        self._vr_out = [by_name[n].valueReference for n in self.outputs]
        self.units = {v.name: (v.unit or (v.declaredType.unit if v.declaredType else None) or "")
                      for v in md.modelVariables}
        self.feedthrough = self._feedthrough(md)
        self.can_rollback = bool(cs.canGetAndSetFMUstate)
        self.max_input_order = max(1, int(cs.maxOutputDerivativeOrder or 1)) \
            if cs.canInterpolateInputs else 0
        self.start_values = dict(start_values or {})
        self._by_name = by_name
        self._dir = None
        self._fmu = None
        self._initialised = False
        self._states = []
        self.log: list = []           # (fmi2Status, message) from the FMU's logger
        self.t = 0.0
        self.event = None             # FMUs report no stop events of their own
        self.failed = ""              # why the last fmi2DoStep failed, "" if it did not

    def _feedthrough(self, md):
        pairs = []
        declared = {u.variable.name: u for u in md.outputs}
        for o in self.outputs:
            unk = declared.get(o)
            if unk is None or unk.dependencies is None:
                deps = self.inputs                      # FMI default: depends on every known
            else:
                deps = [d.name for d in unk.dependencies if d.name in self.inputs]
            pairs += [(i, o) for i in deps]
        return tuple(pairs)

    # --- life cycle ------------------------------------------------------------
    def _instantiate(self):
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi2 import (defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        self._dir = extract(str(self.path))
        self._fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=self._dir,
                              modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                              instanceName=self.name)
        log = self.log

        def logger(env, instance, status, category, message):
            log.append((int(status), (message or b"").decode("utf-8", "replace")))
            del log[:-100]

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        self._callbacks = cb          # the FMU keeps the pointer: keep the object alive
        try:
            self._fmu.instantiate(callbacks=cb, loggingOn=True)
        except Exception:
            self._fmu = None
            raise ModelError(f"FMU {self.path.name}: fmi2Instantiate failed"
                             + (f": {self._last_messages()}" if self.log else "")) from None

    def _last_messages(self, n=3):
        return "; ".join(m.strip() for st, m in self.log[-n:] if m.strip())

    def _apply_start_values(self):
        f = self._fmu
        for name, value in self.start_values.items():
            v = self._by_name.get(name)
            if v is None:
                raise ModelError(f"{self.path.name}: no variable {name!r} to set")
            vr = [v.valueReference]
            number = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            if v.type in ("Real", "Integer", "Enumeration") and not number \
                    or v.type in ("Integer", "Enumeration") and value != int(value) \
                    or v.type == "Boolean" and not isinstance(value, bool):
                raise ModelError(f"{self.path.name}: start value of {name!r} ({v.type}) got {value!r}")
            if v.type == "Real":
                f.setReal(vr, [float(value)])
            elif v.type in ("Integer", "Enumeration"):
                f.setInteger(vr, [int(value)])
            elif v.type == "Boolean":
                f.setBoolean(vr, [bool(value)])
            else:
                f.setString(vr, [str(value)])

    def setup(self, t0: float) -> None:
        if self._fmu is None:
            self._instantiate()
        elif self._initialised:
            self._free_states()
            self._fmu.reset()
        f = self._fmu
        f.setupExperiment(startTime=float(t0))
        self._apply_start_values()
        f.enterInitializationMode()
        f.exitInitializationMode()
        self._initialised = True
        self.t = float(t0)
        self.failed = ""

    def set_inputs(self, T: float, coeffs) -> None:
        if not self._vr_in:
            return
        c = np.asarray(coeffs, dtype=float).reshape(len(self._vr_in), -1)
        if c.shape[1] - 1 > self.max_input_order:
            raise ModelError(f"FMU {self.name!r}: inputs of order {c.shape[1] - 1} given, at most "
                             f"{self.max_input_order} accepted")
        self._fmu.setReal(self._vr_in, [float(v) for v in c[:, 0]])
        for j in range(1, c.shape[1]):
            self._fmu.setRealInputDerivatives(self._vr_in, [j] * len(self._vr_in),
                                              [float(v) * math.factorial(j) for v in c[:, j]])

    def do_step(self, T: float, H: float) -> None:
        from fmpy.fmi1 import FMICallException
        try:
            self._fmu.doStep(currentCommunicationPoint=float(T), communicationStepSize=float(H))
        except FMICallException as exc:
            self.failed = (f"fmi2DoStep({T:.9g}, {H:.6g}) failed ({exc})"
                           + (f": {self._last_messages(1)}" if self.log else ""))
            return
        self.t = float(T) + float(H)

    @property
    def time(self) -> float:
        """The FMU's current communication point [s]."""
        return self.t

    def get_outputs(self) -> np.ndarray:
        if not self._vr_out:
            return np.zeros(0)
        return np.array(self._fmu.getReal(self._vr_out), dtype=float)

    def get_state(self):
        if not self.can_rollback:
            raise ModelError(f"FMU {self.name!r} does not declare canGetAndSetFMUstate: no rollback")
        s = self._fmu.getFMUstate()
        self._states.append(s)
        return (self.t, s)

    def set_state(self, state) -> None:
        if not self.can_rollback:
            raise ModelError(f"FMU {self.name!r} does not declare canGetAndSetFMUstate: no rollback")
        t, s = state
        self._fmu.setFMUstate(s)
        self.t = float(t)
        self.failed = ""

    def get(self, names) -> np.ndarray:
        """Real values of any variables by name (states, locals, parameters)."""
        return np.array(self._fmu.getReal([self._by_name[n].valueReference for n in names]), float)

    def _free_states(self):
        for s in self._states:
            try:
                self._fmu.freeFMUstate(s)
            except Exception:
                pass
        self._states = []

    def close(self) -> None:
        """Terminate and free the instance, remove the extracted files."""
        if self._fmu is not None:
            self._free_states()
            try:
                if self._initialised:
                    self._fmu.terminate()
                self._fmu.freeInstance()
            finally:
                self._fmu = None
                self._initialised = False
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
