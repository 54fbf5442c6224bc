"""A study's own training function, named by its ``trainer: "package.module:function"``.

The module is imported with the spec's folder first on the import path (and stays there, so a
pool worker imports it the same way); the function is called as
``function(config: dict, out_dir: Path, seed: int) -> dict[str, float]``.
"""

from __future__ import annotations

import importlib
import inspect
import operator
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

TrainerFunction = Callable[[dict[str, Any], Path, int], dict[str, float]]
SIGNATURE = "function(config: dict, out_dir: Path, seed: int) -> dict[str, float]"


def load_function(ref: str, folder: Path) -> TrainerFunction:
    """Import ``package.module:function`` from ``folder`` (or the installed packages).

    Raises ValueError saying what was expected: the form, an importable module, a function of
    that name, a callable taking (config, out_dir, seed).
    """
    module_name, _, attr = ref.partition(":")
    if not module_name or not attr:
        raise ValueError(f"'package.module:function' (got {ref!r})")
    path = str(folder.resolve())
    if path not in sys.path:
        sys.path.insert(0, path)
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        if err.name is None or not f"{module_name}.".startswith(f"{err.name}."):
            raise ValueError(f"a module {module_name!r} whose imports are installed (got "
                             f"{err})") from None
        raise ValueError(f"an importable module {module_name!r}, in {folder} or installed "
                         f"(got {ref!r}: {err})") from None
    except Exception as err:  # noqa: BLE001 (the user's module failed to import)
        raise ValueError(f"a module {module_name!r} that imports (got {type(err).__name__}: "
                         f"{err})") from None
    try:
        function = operator.attrgetter(attr)(module)
    except AttributeError:
        raise ValueError(f"a function {attr!r} in module {module_name!r} ({module.__file__})"
                         ) from None
    if not callable(function):
        raise ValueError(f"a callable {SIGNATURE} (got {ref!r}, a {type(function).__name__})")
    try:
        inspect.signature(function).bind({}, Path(), 0)
    except TypeError as err:
        raise ValueError(f"a {SIGNATURE} (got {ref!r}, which cannot take those three "
                         f"arguments: {err})") from None
    except ValueError:  # a builtin without a signature: found out when it is called
        pass
    return function
