"""Imports a library makes at its own import for things a job seldom or never uses, deferred.

:func:`deferred_imports` puts stand-ins for some modules into ``sys.modules`` while a block
runs (typically one ``import``), and takes the ones still in place out afterwards, so that
every later import gets the real module. A stand-in imports the real module the first time
one of its names is called or read, and hands the call or the read on (so a library that
does use what it imported still works, only later). Used for toppra's splines and plots
(:func:`bpfps.trajectory.load_toppra`) and for the BLAS that numba looks for at its import
(:mod:`bpfps.jit`).
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Iterator
from contextlib import contextmanager


class Deferred:
    """A name of a module not imported yet: the module is imported when the name is called
    or an attribute of it is read, and the call or the read goes to the real object."""

    def __init__(self, module: str, name: str | None) -> None:
        self._module, self._name = module, name

    def _real(self):
        if isinstance(sys.modules.get(self._module), DeferredModule):
            del sys.modules[self._module]  # still the stand-in: import the real one
        module = importlib.import_module(self._module)
        return module if self._name is None else getattr(module, self._name)

    def __call__(self, *args, **kwargs):
        return self._real()(*args, **kwargs)

    def __getattr__(self, attribute: str):
        if attribute.startswith("__"):  # the import system probing (__path__, ...)
            raise AttributeError(attribute)
        return getattr(self._real(), attribute)


class DeferredModule(Deferred, types.ModuleType):
    """The stand-in of a module while :func:`deferred_imports` holds it."""

    def __init__(self, module: str, names: tuple[str, ...] | None) -> None:
        types.ModuleType.__init__(self, module)
        Deferred.__init__(self, module, None)
        for name in names or ():
            setattr(self, name, Deferred(module, name))


@contextmanager
def deferred_imports(modules: dict[str, tuple[str, ...] | None]) -> Iterator[None]:
    """Stand-ins for ``modules`` (module → the names imported from it, None: the module
    itself) while the block runs; modules already imported are left as they are. A stand-in
    of a submodule is also an attribute of its parent's stand-in."""
    standing = {
        name: DeferredModule(name, names)
        for name, names in modules.items()
        if name not in sys.modules
    }
    for name, stand_in in standing.items():
        parent, _, child = name.rpartition(".")
        if parent in standing:
            setattr(standing[parent], child, stand_in)
    sys.modules.update(standing)
    try:
        yield
    finally:
        for name, stand_in in standing.items():
            if sys.modules.get(name) is stand_in:
                del sys.modules[name]
