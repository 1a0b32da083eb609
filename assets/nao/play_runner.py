"""Delivers RG-VLMD speech and motion to NAO (or a stand-in) through the `qi` SDK.

Run by `rgvlmd play`: python play_runner.py. It reads JSON lines on standard input and makes
the NAOqi calls at the times they carry; `rgvlmd` owns every decision (what, when, from where)
and `rgvlmd play --dry-run` prints the same calls without a robot.

  {"op": "begin", "robot": URL, "names": [...], "start": [angles] | null,
   "velocity": [rad/s per joint, the mean speed the start and finish moves may use],
   "finish": "previous" | "rest" | "hold"}
  {"op": "speech", "at": s, "service": "ALTextToSpeech", "text": ...}
      (or "service": "ALAudioPlayer" with the WAV's "path" on the robot; before any window)
  {"op": "window", "index": k, "at": s, "kind": "angleInterpolation",
   "angleLists": [...], "timeLists": [...]}
      (or "kind": "angleInterpolationBezier" with "times" and "keys")
  {"op": "end"}     every window has been sent
  {"op": "stop"}    interrupt (also: SIGINT, or standard input closing before "end")

Times `at` count from the synchronised start: the moment the first window is
here and the robot has reached the start posture.

Safe start: the joints' angles and stiffnesses are read, stiffness is switched on, and the arms
and head move to the start posture, timed from the angles read so that no joint's mean speed
exceeds its "velocity". Safe stop (after the last window, or on an
interrupt): on an interrupt every motion task on the joints is killed (killTasksUsingResources,
then stopMove) and the speech is stopped; then, with "previous", the joints go back to the
angles they had before over the lead-in, stiffness still on, and only then get their previous
stiffness back, so no arm ever drops mid-gesture; "rest" calls ALMotion.rest(); "hold" keeps the
last posture with stiffness on.

Each event is one line on standard output: RGVLMD {"event": ..., ...}.
"""
import json
import queue
import signal
import sys
import threading
import time

import qi


def emit(event, **fields):
    fields["event"] = event
    fields["wall"] = time.time()
    sys.stdout.write("RGVLMD " + json.dumps(fields) + "\n")
    sys.stdout.flush()


class Stop(Exception):
    """The delivery is interrupted."""


class Lost(Exception):
    """The robot went away."""


def read_messages(messages, stop_flag, why):
    """Queues the messages; a stop, or the input closing before the end, interrupts at once."""
    ended = False
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        try:
            message = json.loads(line)
        except ValueError as error:
            message = {"op": "bad", "why": str(error)}
        if message.get("op") == "stop":
            stop_flag.set()
        ended = ended or message.get("op") == "end"
        messages.put(message)
    if not ended:
        why.append("the generator went away")
        stop_flag.set()
    messages.put({"op": "eof"})


class Delivery:
    def __init__(self, begin, stop_flag):
        self.begin = begin
        self.names = begin["names"]
        self.stop_flag = stop_flag
        self.session = qi.Session()
        try:
            self.session.connect(begin["robot"])
        except RuntimeError as error:
            raise Lost("cannot connect to %s: %s" % (begin["robot"], error))
        self.lost = threading.Event()
        self.session.disconnected.connect(lambda *_: self.lost.set())
        self.motion = self.call_service("ALMotion")
        self.speech = None
        self.voice = None
        self.previous_angles = None
        self.previous_stiffness = None
        self.tasks = []
        self.speech_future = None
        self.sent = []
        self.t0 = None
        self.audio_id = None
        self.ended = None

    def call_service(self, name):
        try:
            return self.session.service(name)
        except RuntimeError as error:
            raise Lost("the robot has no %s service: %s" % (name, error))

    def guarded(self, what, call, *args, **kwargs):
        try:
            return call(*args, **kwargs)
        except RuntimeError as error:
            raise Lost("%s failed: %s" % (what, error))

    def pause(self, seconds):
        """Sleeps up to `seconds`, raising on an interrupt or a lost connection."""
        if self.stop_flag.wait(seconds):
            raise Stop()
        if self.lost.is_set():
            raise Lost("the connection to the robot was lost")

    def wait_until(self, at):
        """Sleeps until `at` (wall seconds), unless interrupted."""
        while True:
            left = at - time.time()
            if left <= 0:
                return
            self.pause(min(left, 0.05))

    def move_time(self, start, end):
        """Seconds to move from `start` to `end` with no joint above its mean speed."""
        seconds = 0.1
        for a, b, v in zip(start, end, self.begin["velocity"]):
            seconds = max(seconds, abs(b - a) / v)
        return seconds

    def safe_start(self):
        m = self.motion
        self.previous_angles = self.guarded("getAngles", m.getAngles, self.names, True)
        self.previous_stiffness = self.guarded("getStiffnesses", m.getStiffnesses, self.names)
        self.guarded("setStiffnesses", m.setStiffnesses, self.names, 1.0)
        start = self.begin.get("start")
        if start is not None:
            seconds = self.move_time(self.previous_angles, start)
            self.tasks.append(self.guarded(
                "angleInterpolation", m.angleInterpolation,
                self.names, start, seconds, True, _async=True))
            emit("start_posture", seconds=seconds)

    def wait_tasks(self):
        for task in self.tasks:
            while not task.isFinished():
                self.pause(0.02)
            if task.hasError():
                raise Lost("a motion call failed: %s" % task.error())

    def prepare_speech(self, speech):
        self.speech = speech
        self.voice = self.call_service(speech["service"])
        if speech["service"] == "ALAudioPlayer":
            self.audio_id = self.guarded("loadFile", self.voice.loadFile, speech["path"])

    def start_speech(self):
        if not self.speech:
            return
        if self.speech["service"] == "ALTextToSpeech":
            self.speech_future = self.guarded(
                "say", self.voice.say, self.speech["text"], _async=True)
        else:
            self.speech_future = self.guarded(
                "play", self.voice.play, self.audio_id, _async=True)
        emit("call", method=self.speech["service"],
             late=time.time() - (self.t0 + self.speech["at"]))

    def send(self, window):
        if self.t0 is None:
            self.wait_tasks()
            self.tasks = []
            self.t0 = time.time()
            emit("synchronised")
        at = self.t0 + window["at"]
        speech_time = self.t0 + self.speech["at"] if self.speech else None
        if self.speech and self.speech_future is None and speech_time <= at:
            self.wait_until(speech_time)
            self.start_speech()
        self.wait_until(at)
        m = self.motion
        if window["kind"] == "angleInterpolationBezier":
            task = self.guarded("angleInterpolationBezier", m.angleInterpolationBezier,
                                self.names, window["times"], window["keys"], _async=True)
            last = max(t[-1] for t in window["times"])
        else:
            task = self.guarded("angleInterpolation", m.angleInterpolation,
                                self.names, window["angleLists"], window["timeLists"], True,
                                _async=True)
            last = max(t[-1] for t in window["timeLists"])
        self.tasks.append(task)
        self.sent.append((at, last))
        emit("call", method=window["kind"], window=window["index"], late=time.time() - at,
             duration=last)

    def finish_speech_and_motion(self):
        if self.speech and self.speech_future is None and self.t0 is not None:
            self.wait_until(self.t0 + self.speech["at"])
            self.start_speech()
        self.wait_tasks()
        if self.speech_future is not None:
            while not self.speech_future.isFinished():
                self.pause(0.02)

    def interrupt(self):
        self.ended = time.time()
        m = self.motion
        self.guarded("killTasksUsingResources", m.killTasksUsingResources, self.names)
        self.guarded("stopMove", m.stopMove)
        if self.speech_future is not None or self.audio_id is not None:
            self.guarded("stopAll", self.voice.stopAll)

    def safe_stop(self):
        finish = self.begin.get("finish", "previous")
        m = self.motion
        if finish == "rest":
            self.guarded("rest", m.rest)
        elif finish == "previous" and self.previous_angles is not None:
            now = self.guarded("getAngles", m.getAngles, self.names, True)
            self.guarded("angleInterpolation", m.angleInterpolation, self.names,
                         self.previous_angles, self.move_time(now, self.previous_angles), True)
            self.guarded("setStiffnesses", m.setStiffnesses, self.names,
                         self.previous_stiffness)
        emit("finished", finish=finish)

    def delivered(self):
        now = self.ended or time.time()
        motion = 0.0
        for at, last in self.sent:
            motion += max(0.0, min(now - at, last))
        return {
            "windows": len(self.sent),
            "motion_seconds": motion,
            "speech_started": self.speech_future is not None,
        }


def main():
    stop_flag = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop_flag.set())
    signal.signal(signal.SIGTERM, lambda *_: stop_flag.set())
    messages = queue.Queue()
    why = []
    threading.Thread(target=read_messages, args=(messages, stop_flag, why), daemon=True).start()
    begin = messages.get()
    if begin.get("op") != "begin":
        emit("error", message="the first message must be begin")
        sys.exit(2)
    delivery = None
    interrupted = None
    try:
        delivery = Delivery(begin, stop_flag)
        emit("connected")
        delivery.safe_start()
        while True:
            while True:
                try:
                    message = messages.get(timeout=0.05)
                    break
                except queue.Empty:
                    delivery.pause(0)
            op = message.get("op")
            if op == "window":
                delivery.send(message)
            elif op == "speech":
                delivery.prepare_speech(message)
            elif op == "end":
                delivery.finish_speech_and_motion()
                break
            elif op == "stop":
                raise Stop()
            elif op == "eof":
                raise Stop()
            else:
                emit("error", message="unexpected message %r" % message)
                raise Stop()
    except Stop:
        interrupted = why[0] if why else "interrupted"
        try:
            delivery.interrupt()
        except Lost as error:
            emit("lost", message=str(error), delivered=delivery.delivered())
            sys.exit(4)
    except Lost as error:
        emit("lost", message=str(error),
             delivered=delivery.delivered() if delivery else None)
        sys.exit(4)
    try:
        delivery.safe_stop()
    except Lost as error:
        emit("lost", message=str(error), delivered=delivery.delivered())
        sys.exit(4)
    emit("done", interrupted=interrupted, delivered=delivery.delivered())


if __name__ == "__main__":
    main()
