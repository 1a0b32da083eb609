"""Executes an RG-VLMD NAO export on a robot (or a stand-in) through the `qi` SDK.

Run by `rgvlmd play`: python play_runner.py URL EXPORT.json
The export is either angleInterpolation JSON (names, angleLists, timeLists, isAbsolute) or
angleInterpolationBezier JSON (names, times, keys). Prints one JSON line that starts with
RGVLMD_PLAYED: what was delivered.
"""
import json
import sys
import time

import qi


def main():
    url, path = sys.argv[1], sys.argv[2]
    with open(path) as f:
        call = json.load(f)
    session = qi.Session()
    try:
        session.connect(url)
    except RuntimeError as error:
        sys.stderr.write("cannot connect to %s: %s\n" % (url, error))
        sys.exit(3)
    motion = session.service("ALMotion")
    motion.setStiffnesses(["Head", "LArm", "RArm"], 1.0)
    started = time.time()
    if "keys" in call:
        motion.angleInterpolationBezier(call["names"], call["times"], call["keys"])
        kind = "angleInterpolationBezier"
        last = max(t[-1] for t in call["times"])
    else:
        motion.angleInterpolation(call["names"], call["angleLists"], call["timeLists"], call["isAbsolute"])
        kind = "angleInterpolation"
        last = max(t[-1] for t in call["timeLists"])
    print("RGVLMD_PLAYED" + json.dumps({
        "call": kind,
        "joints": len(call["names"]),
        "duration": last,
        "wall_seconds": time.time() - started,
    }))


if __name__ == "__main__":
    main()
