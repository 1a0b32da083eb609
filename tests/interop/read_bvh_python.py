"""Reads a BVH file with the Python `bvh` package and prints what it found as JSON.

Usage: python read_bvh_python.py FILE.bvh
"""
import json
import sys

from bvh import Bvh

with open(sys.argv[1]) as f:
    mocap = Bvh(f.read())

names = mocap.get_joints_names()
print(json.dumps({
    "joints": names,
    "channels": [mocap.joint_channels(n) for n in names],
    "offsets": [list(mocap.joint_offset(n)) for n in names],
    "frames": mocap.nframes,
    "frame_time": mocap.frame_time,
    "first": [float(v) for v in mocap.frames[0]],
    "last": [float(v) for v in mocap.frames[-1]],
}))
