"""A loopback stand-in for NAO: a qi session serving an ALMotion-shaped service that records
every call with its arguments and a timestamp.

Usage: python nao_standin.py LOG.json
Writes the endpoint URL to LOG.json.url (qi logs to standard output), then serves until killed.
"""
import json
import os
import sys
import time

import qi

LOG = sys.argv[1]
calls = []


def record(name, *args):
    calls.append({"method": name, "args": list(args), "time": time.time()})
    with open(LOG + ".tmp", "w") as f:
        json.dump(calls, f)
    os.replace(LOG + ".tmp", LOG)


class ALMotion:
    def setStiffnesses(self, names, stiffness):
        record("setStiffnesses", names, stiffness)

    def angleInterpolation(self, names, angles, times, absolute):
        record("angleInterpolation", names, angles, times, absolute)

    def angleInterpolationBezier(self, names, times, keys):
        record("angleInterpolationBezier", names, times, keys)

    def stopMove(self):
        record("stopMove")


session = qi.Session()
session.listenStandalone("tcp://127.0.0.1:0")
session.registerService("ALMotion", ALMotion())
with open(LOG + ".url.tmp", "w") as f:
    f.write(session.endpoints()[0])
os.replace(LOG + ".url.tmp", LOG + ".url")
while True:
    time.sleep(0.1)
