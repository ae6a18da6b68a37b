"""Public functions that share their name with the module defining them.

``platoonopt.sweep(...)`` and ``platoonopt.compare(...)`` are functions, but importing the
submodule of the same name binds the module to that package attribute. Making the module callable
keeps both spellings working: ``platoonopt.sweep(...)`` and ``platoonopt.sweep.sweep(...)``.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any


def make_module_callable(module_name: str, function: Callable[..., Any]) -> None:
    """Calling the module ``module_name`` calls ``function``."""

    class _CallableModule(types.ModuleType):
        __doc__ = sys.modules[module_name].__doc__

        def __call__(self, *args: Any, **kwargs: Any) -> Any:
            return function(*args, **kwargs)

    sys.modules[module_name].__class__ = _CallableModule
