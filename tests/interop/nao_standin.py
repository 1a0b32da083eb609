"""A loopback stand-in for NAO: a qi session serving ALMotion, ALTextToSpeech and
ALAudioPlayer shaped services that record every call with its arguments and a timestamp.

Blocking calls block as on the robot: angleInterpolation until its last key time, say for an
estimate of the speech's length, play for the WAV's length; killTasksUsingResources and stopAll
end them early. The joints start at zero angles with stiffness 0.

Usage: python nao_standin.py LOG.jsonl
Appends one JSON object per call to LOG.jsonl, writes the endpoint URL to LOG.jsonl.url (qi
logs to standard output), then serves until killed.
"""
import json
import os
import sys
import threading
import time
import wave

import qi

LOG = sys.argv[1]
lock = threading.Lock()
log = open(LOG, "a")


def record(service, name, *args):
    line = json.dumps({"service": service, "method": name, "args": list(args), "time": time.time()})
    with lock:
        log.write(line + "\n")
        log.flush()


def last_time(times):
    if isinstance(times, (int, float)):
        return float(times)
    flat = [t[-1] if isinstance(t, list) else t for t in times]
    return float(max(flat))


@qi.multiThreaded()
class ALMotion:
    def __init__(self):
        self.killed = threading.Event()
        self.stiffness = {}

    def _run(self, seconds):
        self.killed.clear()
        self.killed.wait(seconds)

    def getAngles(self, names, use_sensors):
        record("ALMotion", "getAngles", names, use_sensors)
        return [0.0 for _ in names]

    def getStiffnesses(self, names):
        record("ALMotion", "getStiffnesses", names)
        return [self.stiffness.get(n, 0.0) for n in names]

    def setStiffnesses(self, names, stiffness):
        record("ALMotion", "setStiffnesses", names, stiffness)
        values = stiffness if isinstance(stiffness, list) else [stiffness] * len(names)
        self.stiffness.update(zip(names, values))

    def angleInterpolation(self, names, angles, times, absolute):
        record("ALMotion", "angleInterpolation", names, angles, times, absolute)
        self._run(last_time(times))

    def angleInterpolationBezier(self, names, times, keys):
        record("ALMotion", "angleInterpolationBezier", names, times, keys)
        self._run(last_time(times))

    def killTasksUsingResources(self, names):
        record("ALMotion", "killTasksUsingResources", names)
        self.killed.set()

    def stopMove(self):
        record("ALMotion", "stopMove")

    def rest(self):
        record("ALMotion", "rest")


@qi.multiThreaded()
class ALTextToSpeech:
    def __init__(self):
        self.stopped = threading.Event()

    def say(self, text):
        record("ALTextToSpeech", "say", text)
        self.stopped.clear()
        self.stopped.wait(0.3 * len(text.split()))

    def stopAll(self):
        record("ALTextToSpeech", "stopAll")
        self.stopped.set()


@qi.multiThreaded()
class ALAudioPlayer:
    def __init__(self):
        self.stopped = threading.Event()
        self.files = {}

    def loadFile(self, path):
        record("ALAudioPlayer", "loadFile", path)
        with wave.open(path) as w:
            seconds = w.getnframes() / w.getframerate()
        self.files[len(self.files) + 1] = seconds
        return len(self.files)

    def play(self, file_id):
        record("ALAudioPlayer", "play", file_id)
        self.stopped.clear()
        self.stopped.wait(self.files[file_id])

    def stopAll(self):
        record("ALAudioPlayer", "stopAll")
        self.stopped.set()


session = qi.Session()
session.listenStandalone("tcp://127.0.0.1:0")
session.registerService("ALMotion", ALMotion())
session.registerService("ALTextToSpeech", ALTextToSpeech())
session.registerService("ALAudioPlayer", ALAudioPlayer())
with open(LOG + ".url.tmp", "w") as f:
    f.write(session.endpoints()[0])
os.replace(LOG + ".url.tmp", LOG + ".url")
while True:
    time.sleep(0.1)
