"""Names a package exports but imports only when first used (PEP 562 module ``__getattr__``).

The packages that wrap MuJoCo, torch or OpenCV use it so that importing them stays cheap.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_getattr(package: str, table: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` that imports ``table[name]`` on the first use of ``name``.

    Parameters
    ----------
    package : str
        The package's dotted name, for the error message.
    table : mapping of str to str
        Exported name -> dotted name of the module that defines it.

    Returns
    -------
    callable
        ``__getattr__(name)``: the named object; ``AttributeError`` for a name not in ``table``.
    """

    def __getattr__(name: str) -> Any:
        if name in table:
            return getattr(importlib.import_module(table[name]), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
