"""The MakeHuman CC0 body: shape from macro targets, clothes and hair proxies, BVH motion, skinning.

Run-time assets live in studio/assets/makehuman and studio/assets/motions (packed from
../shared by scripts/pack_makehuman_assets.py).
"""
from .body import MakeHumanCharacter
from .params import BodyParams, body_ids, body_params, sample_body
from .retarget import Motion, load_motion, motion_names

__all__ = ["BodyParams", "MakeHumanCharacter", "Motion", "body_ids", "body_params",
           "load_motion", "motion_names", "sample_body"]
