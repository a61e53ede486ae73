"""A device model on its own, as the stability labs simulate it (``study lab zwidth``,
``posture``): found by name as a protocol finds it, with ``device.*`` and ``controller.*``
overrides checked and located as a protocol's ``--set`` is."""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple, Sequence

import pydantic

from study.control.sampling import ControllerConfig
from study.devices.arm_config import ArmDeviceConfig
from study.devices.models import device_model_dirs, find_device_model
from study.devices.one_dof_config import OneDofDeviceConfig
from study.errors import ProtocolError, StudyError
from study.param_paths import get_path, parse_path, set_path
from study.protocol.load import _parse_value, error_location
from study.protocol.yaml_source import dotted, load_yaml

__all__ = ["DeviceAlone", "load_device_alone"]


class DeviceAlone(NamedTuple):
    """A device model with its overrides applied."""

    config: Any
    """Its validated config: a :class:`~study.devices.one_dof_config.OneDofDeviceConfig` or an
    :class:`~study.devices.arm_config.ArmDeviceConfig`."""
    period_s: float
    """The controller's sampling period, s (1 kHz unless ``controller.rate_hz`` is set)."""
    folder: Path
    """The folder of its ``NAME.yaml`` (where an arm's URDF is found)."""


def load_device_alone(name: str, overrides: Sequence[str]) -> DeviceAlone:
    """The device model ``name`` (``device_models/NAME.yaml``, searched from the working folder
    as :func:`~study.devices.models.device_model_dirs` says) with ``overrides`` applied.

    Parameters
    ----------
    name : str
        The device model's name.
    overrides : sequence of str
        ``path=value`` assignments (the value read as YAML) of the device's parameters
        (``device.damping=0.0035``, in the model's units) or the controller's
        (``controller.rate_hz=1000``, Hz).

    Raises
    ------
    StudyError
        If there is no such model, or its type has no Z-width.
    ProtocolError
        If an override names no parameter or its value is refused, located at ``--set ITEM``
        or at the parameter.
    """
    here = Path.cwd() / "zwidth"
    path = find_device_model(name, here)
    if path is None:
        names = sorted({p.stem for d in device_model_dirs(here) if d.is_dir() for p in d.glob("*.yaml")})
        raise StudyError(f"--device: no device model {name!r} (available: {', '.join(names)})")
    data, _ = load_yaml(path.read_text(encoding="utf-8"), str(path))
    kinds = {"impedance_1dof": OneDofDeviceConfig, "arm": ArmDeviceConfig}
    model = kinds.get(data.get("type") if isinstance(data, dict) else None)
    if model is None:
        raise StudyError(f"{path}: device type {data.get('type')!r} has no Z-width "
                         f"(types: {', '.join(kinds)})")
    tree = {"device": {"model": name, **data}, "controller": {"rate_hz": 1000.0}}
    for item in overrides:
        if "=" not in item:
            raise ProtocolError("expected path=value, e.g. device.damping=0.0035", path=f"--set {item}")
        key, text = item.split("=", 1)
        try:
            parts = parse_path(key.strip())
            if parts[0] not in tree:
                raise KeyError(f"{parts[0]!r} is neither device nor controller")
            if parts[0] == "device":
                allowed = set(model.model_fields) - {"model", "type"}
                if len(parts) < 2 or parts[1] not in allowed:
                    raise KeyError(f"{name} has no parameter {dotted(parts[1:])!r} (allowed: "
                                   f"{', '.join(sorted(allowed))})")
                get_path(tree, parts)
            set_path(tree, parts, _parse_value(text))
        except (ValueError, KeyError) as exc:
            raise ProtocolError(str(exc.args[0]), path=f"--set {item}") from None
    for section, cls in (("device", model), ("controller", ControllerConfig)):
        try:
            tree[section] = cls.model_validate(tree[section])
        except pydantic.ValidationError as exc:
            err = exc.errors(include_url=False)[0]
            where = dotted((section, *error_location(err)))
            raise ProtocolError(err["msg"].removeprefix("Value error, "), path=where) from None
    return DeviceAlone(tree["device"], tree["controller"].period_s, path.parent)
