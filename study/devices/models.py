"""Where device models are found: a lab's folders first, then the models this package ships.

A device model is a YAML sidecar ``NAME.yaml`` (with its URDF beside it for an arm). The models
of the source papers ship inside the package (``study/device_models``, the repository's
``device_models/``), so a non-editable install has them too.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

__all__ = ["shipped_models_dir", "device_model_dirs", "find_device_model"]


def shipped_models_dir() -> Path:
    """The folder of the device models shipped with the package."""
    return Path(str(resources.files("study") / "device_models"))


def device_model_dirs(protocol_file: str | Path) -> list[Path]:
    """Folders searched for ``NAME.yaml``, in order.

    ``$STUDY_DEVICE_MODELS`` (``os.pathsep``-separated), then ``device_models/`` beside the
    protocol and one level up (a project with ``protocols/`` and ``device_models/``), then the
    models shipped with the package.
    """
    dirs = [Path(p) for p in os.environ.get("STUDY_DEVICE_MODELS", "").split(os.pathsep) if p]
    here = Path(protocol_file).resolve().parent
    dirs += [here / "device_models", here.parent / "device_models", shipped_models_dir()]
    return dirs


def find_device_model(name: str, protocol_file: str | Path) -> Path | None:
    """The sidecar ``NAME.yaml`` of the first folder of :func:`device_model_dirs` that has one."""
    for folder in device_model_dirs(protocol_file):
        candidate = folder / f"{name}.yaml"
        if candidate.is_file():
            return candidate
    return None
