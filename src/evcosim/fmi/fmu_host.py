"""Python side of the FMI interface of an exported evcosim FMU.

Copied into every FMU's resources as ``evcosim_fmu_host.py``; the FMU's C
library (``fmi2_python.c``) puts the resources folder on ``sys.path``, imports
this module and calls :func:`instantiate` and :func:`drain`, then the slave's
methods (PythonFMU's ``Fmi2Slave`` interface: ``set_real(vrs, values)``,
``get_real(vrs)``, ``do_step(t, h)``, ...). It imports nothing of evcosim: the
entry script of the FMU chooses which evcosim to use.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
from pathlib import Path

_ENTRIES: dict = {}     # resources folder -> the FMU's entry module


def _entry(resources: Path):
    """The FMU's entry script, loaded once per resources folder under a name of
    its own (two FMUs of the same role in one process do not share a module)."""
    mod = _ENTRIES.get(resources)
    if mod is None:
        name = (resources / "slavemodule.txt").read_text().strip()
        unique = f"{name}_{hashlib.sha1(str(resources).encode()).hexdigest()[:12]}"
        spec = importlib.util.spec_from_file_location(unique, resources / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[unique] = mod
        spec.loader.exec_module(mod)
        _ENTRIES[resources] = mod
    return mod


def instantiate(resources: str, instance_name: str, visible: int):
    """A new slave of the FMU whose resources folder is ``resources``."""
    from pythonfmu import Fmi2Slave
    mod = _entry(Path(resources))
    classes = [c for c in vars(mod).values()
               if isinstance(c, type) and issubclass(c, Fmi2Slave) and c.__module__ == mod.__name__]
    if len(classes) != 1:
        raise RuntimeError(f"{mod.__file__}: expected one Fmi2Slave class, found {len(classes)}")
    return classes[0](instance_name=instance_name, resources=resources, visible=bool(visible))


def drain(slave) -> list:
    """The slave's queued log messages as (status, category, text), queue emptied."""
    queue = slave._get_log_queue()
    out = [(int(m.status), str(m.category or ""), str(m.msg)) for m in queue]
    del queue[:]
    return out
