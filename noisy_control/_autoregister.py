"""Register our Gymnasium IDs the moment ``gymnasium.envs`` is imported, with no import of ours.

Gymnasium 1.x removed the ``gymnasium.envs`` entry-point plugins, so ``noisy_control.pth``
(installed into site-packages) imports this module at interpreter start. It only installs an import
hook: nothing heavy (no gymnasium, dm_control or torch) is imported until the user imports
gymnasium, and then only the ID table is registered (entry points stay lazy strings).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

_TARGET = "gymnasium.envs"


class _RegisterAfterLoad(importlib.abc.Loader):
    """Wraps gymnasium.envs's own loader and registers our IDs once it has run."""

    def __init__(self, inner: importlib.abc.Loader) -> None:
        self._inner = inner

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self._inner.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._inner.exec_module(module)
        try:
            from noisy_control.registry import register_envs

            register_envs()
        except Exception as error:  # never break `import gymnasium` for our sake
            warnings.warn(f"noisy-control could not register its environments: {error!r}", stacklevel=2)


class _GymnasiumEnvsFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path, target=None):  # type: ignore[no-untyped-def]
        if fullname != _TARGET:
            return None
        sys.meta_path.remove(self)  # one shot: find the real spec with the remaining finders
        spec = importlib.machinery.PathFinder.find_spec(fullname, path, target)
        if spec is not None and spec.loader is not None:
            spec.loader = _RegisterAfterLoad(spec.loader)
        return spec


def install() -> None:
    if _TARGET in sys.modules:  # gymnasium already imported: register now
        from noisy_control.registry import register_envs

        register_envs()
    elif not any(isinstance(finder, _GymnasiumEnvsFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _GymnasiumEnvsFinder())
