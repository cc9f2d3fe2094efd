"""Mapping: cameras (eq. 5-6), the per-face coverage map, and Table 4's feasibility models.

`coverage` needs a `caveswarm.cave.Cave` and is imported from its module
(`from caveswarm.mapping.coverage import CoverageMap`), so that the light parts stay light.
"""

from caveswarm.mapping.camera import (
    DEFAULT_CAMERA,
    CameraModel,
    SphereXRig,
    ViewSet,
    camera_range_m,
    res_mm2_per_px,
    rotation_world_to_camera,
)
from caveswarm.mapping.feasibility import (
    MODELS,
    MapTimeModel,
    MissionSetup,
    Table4,
    hops_eq8,
    register_model,
    robots_needed,
    table4,
)

__all__ = [
    "DEFAULT_CAMERA",
    "MODELS",
    "CameraModel",
    "MapTimeModel",
    "MissionSetup",
    "SphereXRig",
    "Table4",
    "ViewSet",
    "camera_range_m",
    "hops_eq8",
    "register_model",
    "res_mm2_per_px",
    "robots_needed",
    "rotation_world_to_camera",
    "table4",
]
