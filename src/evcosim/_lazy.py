"""Package exports loaded on first use (PEP 562), so that importing a package's
command-line module does not load numpy and numba for commands that never use them."""

from __future__ import annotations

import importlib


def lazy_exports(package: str, modules: dict[str, tuple[str, ...]]):
    """``(__getattr__, __dir__, __all__)`` of ``package``, whose public names live in
    its submodules: ``modules`` maps submodule -> the names it exports."""
    where = {name: mod for mod, names in modules.items() for name in names}

    def __getattr__(name):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{where[name]}"), name)

    def __dir__():
        return sorted(where)

    return __getattr__, __dir__, sorted(where)
