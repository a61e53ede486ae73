"""Simulated haptic devices: the 1-DOF impedance display and URDF arms (one, or a batch).

The configurations (light: pydantic only) are what a protocol validates; the devices themselves
load scipy or Pinocchio and are imported on first use.
"""

from study.devices.contract import Device
from study.lazy import lazy_exports

__all__ = ["Device", "OneDofDeviceConfig", "ArmDeviceConfig", "load_arm_config",
           "shipped_models_dir", "device_model_dirs", "find_device_model",
           "DiscretePlant", "discretise", "OneDofDevice", "ArmDevice", "ArmBatch"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "OneDofDeviceConfig": "study.devices.one_dof_config",
    "ArmDeviceConfig": "study.devices.arm_config",
    "load_arm_config": "study.devices.arm_config",
    "shipped_models_dir": "study.devices.models",
    "device_model_dirs": "study.devices.models",
    "find_device_model": "study.devices.models",
    "DiscretePlant": "study.devices.one_dof",
    "discretise": "study.devices.one_dof",
    "OneDofDevice": "study.devices.one_dof",
    "ArmDevice": "study.devices.arm",
    "ArmBatch": "study.devices.arm_batch",
})
