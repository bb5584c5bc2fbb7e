"""Imports a BVH file with Blender's own importer and compares the posed bone heads with the
expected joint positions (BVH's Y-up turned into Blender's Z-up: (x, y, z) -> (x, -z, y))."""
import sys

import bpy
from common import close, fail, load

path, expected_path = sys.argv[1], sys.argv[2]
want = load(expected_path)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=path, global_scale=1.0, frame_start=1, use_fps_scale=False, rotate_mode="NATIVE", axis_forward="-Z", axis_up="Y")
armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
bones = armature.pose.bones
for name in want["names"]:
    if name not in bones:
        fail(f"no bone {name}; bones: {[b.name for b in bones]}")
for i in range(want["frames"]):
    bpy.context.scene.frame_set(i + 1)
    for name, positions in want["markers"].items():
        head = armature.matrix_world @ bones[name].head
        x, y, z = positions[i]
        close(f"bone {name} frame {i}", [head.x, head.y, head.z], [x, -z, y], want["tolerance"])
print(f"blender {bpy.app.version_string}: {len(want['markers'])} bone heads x {want['frames']} frames match")
