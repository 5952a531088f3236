"""Readers of the real recordings others made (the shared data folder, never committed).

Each module reads one source into the project's own types. The folder comes from an
argument, else the ``HULIDAR_DATA`` environment variable, else ``../shared/data`` beside
the checkout or ``/work/shared/data``; when none exists the error says how to give it.
"""

from __future__ import annotations

import os
from pathlib import Path

from slam.errors import InputError

ENV = "HULIDAR_DATA"
_REPO = Path(__file__).resolve().parent.parent.parent
CANDIDATES = (_REPO.parent / "shared" / "data", Path("/work/shared/data"))


def find_data_dir() -> Path | None:
    """The real-data folder if there is one (``HULIDAR_DATA`` first), else None."""
    env = os.environ.get(ENV)
    if env:
        return Path(env) if Path(env).is_dir() else None
    return next((p for p in CANDIDATES if p.is_dir()), None)


def data_dir(folder: str | Path | None = None) -> Path:
    """The real-data folder: ``folder`` if given, else ``find_data_dir()``; an InputError
    that names the places looked at when it is absent."""
    if folder is not None:
        path = Path(folder)
        if not path.is_dir():
            raise InputError(f"{path}: no such real-data folder")
        return path
    found = find_data_dir()
    if found is None:
        looked = os.environ.get(ENV) or " or ".join(str(p) for p in CANDIDATES)
        raise InputError(
            f"the real-data folder is absent (looked at {looked}); set {ENV}=/path/to/shared/data"
        )
    return found


def data_file(folder: str | Path | None, *parts: str) -> Path:
    """A file of the real-data folder; an InputError naming it when it is missing."""
    path = data_dir(folder).joinpath(*parts)
    if not path.exists():
        raise InputError(f"{path}: missing from the real-data folder")
    return path
