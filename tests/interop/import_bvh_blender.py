"""Imports a BVH file with Blender's own importer and prints the armature as JSON.

Usage: blender -b --factory-startup --python import_bvh_blender.py -- FILE.bvh FRAME
Prints one line starting with RGVLMD_JSON: bone names, the action's frame range and the world
head position of every bone at FRAME (Blender's Z-up frame, file units).
"""
import builtins
import json
import sys

import bpy

# Debian 12's Blender 3.4 importer opens files with mode "rU", which Python 3.11 rejects.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u

path, frame = sys.argv[sys.argv.index("--") + 1:][:2]
bpy.ops.object.select_all(action="SELECT")
bpy.ops.object.delete()
result = bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
scene = bpy.context.scene
scene.frame_set(int(frame))
heads = {b.name: list(armature.matrix_world @ b.head) for b in armature.pose.bones}
print("RGVLMD_JSON" + json.dumps({
    "result": list(result),
    "bones": [b.name for b in armature.data.bones],
    "frame_start": armature.animation_data.action.frame_range[0],
    "frame_end": armature.animation_data.action.frame_range[1],
    "heads": heads,
}))
