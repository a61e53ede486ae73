"""Virtual environments rendered to the device: the virtual wall and the pick-and-place scene
(pymunk geometry). Configurations are light; the scenes load pymunk on first use."""

from study.lazy import lazy_exports

__all__ = ["CouplingConfig", "VirtualWallConfig", "VirtualWall", "PickPlaceConfig",
           "PickPlaceScene", "world_to_scene", "scene_to_world"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "CouplingConfig": "study.environments.virtual_wall_config",
    "VirtualWallConfig": "study.environments.virtual_wall_config",
    "VirtualWall": "study.environments.virtual_wall",
    "PickPlaceConfig": "study.environments.pick_place_config",
    "world_to_scene": "study.environments.pick_place_config",
    "scene_to_world": "study.environments.pick_place_config",
    "PickPlaceScene": "study.environments.pick_place",
})
