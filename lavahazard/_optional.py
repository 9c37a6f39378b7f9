"""Optional dependencies: import one, or say in one line which extra installs it.

The package is installed from a clone, so the hint is ``pip install '.[extra]'`` run in the
clone's folder.
"""

from __future__ import annotations

import importlib

from .errors import MissingDependencyError

__all__ = ["install_hint", "require"]


def install_hint(extra: str) -> str:
    """Return the command that installs an extra from a clone of lavahazard."""
    return f"pip install '.[{extra}]' in the lavahazard clone"


def require(module: str, *, extra: str, purpose: str):
    """Import an optional module, or raise a one-line error naming the extra to install.

    Parameters
    ----------
    module : str
        Module to import (``"rasterio"``, ``"pyogrio"``, ``"distributed"``, ...).
    extra : str
        The lavahazard extra that installs it (``"geo"``, ``"dask"``, ...).
    purpose : str
        What needs it, as the start of the message ("writing a GeoTIFF").

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingDependencyError
        If the module cannot be imported.
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependencyError(
            f"{purpose} needs {module}, which is not installed: {install_hint(extra)}"
        ) from None
