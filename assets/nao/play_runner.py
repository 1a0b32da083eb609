"""Delivers RG-VLMD speech and motion to NAO (or a stand-in) through the `qi` SDK.

Run by `rgvlmd play`: python play_runner.py URL. It connects at once, then reads JSON lines on
standard input and makes the NAOqi calls at the times they carry; `rgvlmd` owns every decision
(what, when, from where) and `rgvlmd play --dry-run` prints the same calls without a robot.

  {"op": "begin", "names": [...], "start": [angles] | null,
   "velocity": [rad/s per joint, the mean speed the start and finish moves may use],
   "finish": "previous" | "rest" | "hold"}
  {"op": "speech", "at": s, "service": "ALTextToSpeech", "text": ...}
      (or "service": "ALAudioPlayer" with the WAV's "path" on the robot; before any window)
  {"op": "window", "index": k, "at": s, "kind": "angleInterpolation",
   "angleLists": [...], "timeLists": [...]}
      (or "kind": "angleInterpolationBezier" with "times" and "keys")
  {"op": "cut", "speech_stop_at": s | null, "rebase": bool}
      the executive's switch: every motion task is killed now, the speech is stopped at
      `speech_stop_at` (from the synchronised start: the end of the word being said; now when
      null); with "rebase" the synchronised start is taken again, so that a replanned turn's
      speech and windows are timed from its first window's arrival (not before the old
      speech has stopped), as a delivery's first are
  {"op": "end"}     every window has been sent
  {"op": "stop"}    interrupt (also: SIGINT, SIGTERM, or standard input closing before "end")

A window's "at" may be "now": it starts as soon as it arrives (a reactive gesture).

Times `at` count from the synchronised start: the moment the first window is here and the
robot has reached the start posture. A window never starts before the one before it has ended
(a late window delays the rest rather than cutting a window short, which could jump).

Safe start: the joints' angles and stiffnesses are read, stiffness is switched on, and the head
and arms move to the start posture. Safe stop (after the last window, or on an interrupt or a
failed call): on an interrupt every motion task on the joints is killed
(killTasksUsingResources, then stopMove) and the speech is stopped; then, with "previous", the
joints go back to the angles read at the start, stiffness still on, and only then get their
previous stiffness back, so no arm drops mid-gesture; "rest" calls ALMotion.rest(); "hold"
keeps the last posture with stiffness on. The start and finish moves are timed so that no
joint's mean speed exceeds its "velocity", and move the head pitch to 0 before turning the yaw
(pitch 0 is inside the yaw/pitch coupling range at every yaw), so the head never cuts a corner
of that range.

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


class CutNow(Exception):
    """The executive has cut the delivery: whatever the runner waits for is dropped. Raised
    when the cut is seen waiting (its marker still queued) or when its marker comes up."""

    def __init__(self, marker_taken=False):
        Exception.__init__(self)
        self.marker_taken = marker_taken


class Lost(Exception):
    """The connection to the robot is gone: nothing more can be sent."""


class Failed(Exception):
    """A call failed on a robot that is still there: stop safely, then report."""


def read_messages(messages, stop_flag, why, cuts):
    """Queues the messages; a stop, or the input closing before "end", interrupts at once. A
    cut jumps the queue (the windows queued before it are the old plan's and are dropped up
    to its marker)."""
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
        if message.get("op") == "cut":
            cuts.put(message)
            messages.put({"op": "cut_marker"})
            continue
        messages.put(message)
    if not ended:
        why.append("the generator went away")
        stop_flag.set()
    messages.put({"op": "eof"})


class Delivery:
    def __init__(self, url, stop_flag, cuts):
        self.stop_flag = stop_flag
        self.cuts = cuts
        self.lost = threading.Event()
        self.session = qi.Session()
        try:
            self.session.connect(url)
        except RuntimeError as error:
            raise Lost("cannot connect to %s: %s" % (url, error))
        self.session.disconnected.connect(lambda *_: self.lost.set())
        self.motion = self.call_service("ALMotion")
        self.begin = None
        self.names = []
        self.speech = None
        self.voice = None
        self.previous_angles = None
        self.previous_stiffness = None
        self.start_move = None
        self.tasks = []
        self.speech_future = None
        self.sent = []
        self.t0 = None
        self.not_before = 0.0
        self.free_at = 0.0
        self.audio_id = None
        self.ended = None
        self.pending_stop = None
        self.spoke = False

    def call_service(self, name):
        try:
            return self.session.service(name)
        except RuntimeError as error:
            if self.lost.is_set() or not self.session.isConnected():
                raise Lost("the connection to the robot was lost")
            raise Failed("the robot has no %s service: %s" % (name, error))

    def guarded(self, what, call, *args, **kwargs):
        try:
            return call(*args, **kwargs)
        except RuntimeError as error:
            if self.lost.is_set() or not self.session.isConnected():
                raise Lost("%s failed: the connection to the robot was lost (%s)" % (what, error))
            raise Failed("%s failed: %s" % (what, error))

    def pause(self, seconds):
        """Sleeps up to `seconds`, raising on an interrupt or a lost connection; stops a cut
        speech when its time has come."""
        if self.stop_flag.wait(seconds):
            raise Stop()
        if self.lost.is_set():
            raise Lost("the connection to the robot was lost")
        if not self.cuts.empty():
            raise CutNow()
        self.stop_speech_due()

    def stop_speech_due(self, wait=False):
        """Stops the speech of a cut when its word has ended (waiting for it with `wait`)."""
        if self.pending_stop is None:
            return
        voice, when = self.pending_stop
        if wait:
            while time.time() < when:
                if self.stop_flag.wait(min(when - time.time(), 0.01)):
                    raise Stop()
        if time.time() >= when:
            self.pending_stop = None
            self.guarded("stopAll", voice.stopAll)
            emit("speech_stopped", late=time.time() - when)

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

    def safe_move(self, start, end, interruptible=False):
        """Blocking moves from `start` to `end`: head pitch to 0 first when the yaw turns. An
        interruptible move ends at the phase boundary after an interrupt."""
        yaw, pitch = self.names.index("HeadYaw"), self.names.index("HeadPitch")
        phases = [list(end)]
        if abs(end[yaw] - start[yaw]) > 1e-6:
            level_start = list(start)
            level_start[pitch] = 0.0
            level_end = list(end)
            level_end[pitch] = 0.0
            phases = [level_start, level_end, list(end)]
        at = list(start)
        for target in phases:
            if interruptible and self.stop_flag.is_set():
                return
            seconds = self.move_time(at, target)
            self.guarded("angleInterpolation", self.motion.angleInterpolation,
                         self.names, target, [seconds] * len(self.names), True)
            at = target

    def safe_start(self, begin):
        if self.stop_flag.is_set():
            raise Stop()
        self.begin = begin
        self.names = begin["names"]
        m = self.motion
        self.previous_angles = self.guarded("getAngles", m.getAngles, self.names, True)
        self.previous_stiffness = self.guarded("getStiffnesses", m.getStiffnesses, self.names)
        self.guarded("setStiffnesses", m.setStiffnesses, self.names, 1.0)
        start = begin.get("start")
        if start is not None:
            outcome = {}

            def move():
                try:
                    self.safe_move(self.previous_angles, start, interruptible=True)
                except Exception as error:  # reported by wait_start
                    outcome["error"] = error

            self.start_move = (threading.Thread(target=move, daemon=True), outcome)
            self.start_move[0].start()
            emit("start_posture")

    def wait_start(self):
        if self.start_move is None:
            return
        thread, outcome = self.start_move
        while thread.is_alive():
            self.pause(0.01)
        self.start_move = None
        if "error" in outcome:
            raise outcome["error"]

    def wait_tasks(self):
        self.wait_start()
        for task in self.tasks:
            while not task.isFinished():
                self.pause(0.02)
            if task.hasError():
                raise Failed("a motion call failed: %s" % task.error())

    def prepare_speech(self, speech):
        self.speech = speech
        self.voice = self.call_service(speech["service"])
        if speech["service"] == "ALAudioPlayer":
            self.audio_id = self.guarded("loadFile", self.voice.loadFile, speech["path"])

    def speech_due(self, at):
        """Starts the speech if it is due by `at` and not started yet (waiting until its time)."""
        if self.speech is None or self.speech_future is not None or self.t0 is None:
            return
        speech_time = self.t0 + self.speech["at"]
        if speech_time > at:
            return
        self.wait_until(speech_time)
        if self.speech["service"] == "ALTextToSpeech":
            self.speech_future = self.guarded(
                "say", self.voice.say, self.speech["text"], _async=True)
        else:
            self.speech_future = self.guarded(
                "play", self.voice.play, self.audio_id, _async=True)
        self.spoke = True
        emit("call", method=self.speech["service"], late=time.time() - speech_time)

    def cut(self, message):
        """The executive's switch: motion killed now, speech stopped at its word's end. The
        start move is not cut short: what follows was generated from the start posture."""
        self.wait_start()
        now = time.time()
        if self.names:
            self.guarded("killTasksUsingResources", self.motion.killTasksUsingResources,
                         self.names)
        self.tasks = []
        self.free_at = now
        stops = now
        if self.speech_future is not None:
            stop_at = message.get("speech_stop_at")
            when = now if stop_at is None or self.t0 is None else self.t0 + stop_at
            stops = max(when, now)
            self.pending_stop = (self.voice, stops)
        self.speech = None
        self.speech_future = None
        if message.get("rebase"):
            # The next turn starts with its first window, once the old speech has stopped.
            self.t0 = None
            self.not_before = stops
        emit("cut", rebase=bool(message.get("rebase")))

    def send(self, window):
        if self.t0 is None:
            self.wait_start()
            self.t0 = max(time.time(), self.not_before)
            emit("synchronised", clock=self.t0)
        if window["at"] == "now":
            window = dict(window, at=time.time() - self.t0)
        at = max(self.t0 + window["at"], self.free_at)
        self.speech_due(at)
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
        called = time.time()
        self.free_at = called + last
        self.tasks.append(task)
        self.sent.append((called, last))
        emit("call", method=window["kind"], window=window["index"],
             late=called - (self.t0 + window["at"]), duration=last)

    def finish_speech_and_motion(self):
        if self.speech is not None and self.t0 is not None:
            self.speech_due(float("inf"))
        self.stop_speech_due(wait=True)
        self.wait_tasks()
        if self.speech_future is not None:
            while not self.speech_future.isFinished():
                self.pause(0.02)

    def interrupt(self):
        self.ended = time.time()
        m = self.motion
        if self.names:
            self.guarded("killTasksUsingResources", m.killTasksUsingResources, self.names)
        self.guarded("stopMove", m.stopMove)
        if self.speech_future is not None or self.audio_id is not None:
            self.guarded("stopAll", self.voice.stopAll)
        if self.pending_stop is not None:
            self.guarded("stopAll", self.pending_stop[0].stopAll)
            self.pending_stop = None
        if self.start_move is not None:
            self.start_move[0].join(timeout=5.0)

    def safe_stop(self):
        if self.begin is None:
            return
        finish = self.begin.get("finish", "previous")
        m = self.motion
        if finish == "rest":
            self.guarded("rest", m.rest)
        elif finish == "previous" and self.previous_angles is not None:
            now = self.guarded("getAngles", m.getAngles, self.names, True)
            self.safe_move(now, self.previous_angles)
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
            "speech_started": self.spoke,
        }


def next_message(messages, delivery):
    """The next message; while waiting, starts the speech when it is due."""
    while True:
        try:
            return messages.get(timeout=0.02)
        except queue.Empty:
            delivery.pause(0)
            delivery.speech_due(time.time())


def drop_until_marker(messages, delivery):
    """Drops the messages queued before a cut's marker: the old plan's windows."""
    while True:
        message = messages.get()
        if message.get("op") == "cut_marker":
            return
        if message.get("op") == "eof":
            raise Stop()


def run(delivery, messages):
    while True:
        try:
            step(delivery, messages)
        except CutNow as cut:
            delivery.cut(delivery.cuts.get())
            if not cut.marker_taken:
                drop_until_marker(messages, delivery)
            continue
        except Finished:
            return


class Finished(Exception):
    """Every window has been delivered."""


def step(delivery, messages):
    """Takes and carries out the next message."""
    while True:
        message = next_message(messages, delivery)
        op = message.get("op")
        if op == "begin":
            delivery.safe_start(message)
        elif op == "speech":
            delivery.prepare_speech(message)
        elif op == "window":
            delivery.send(message)
        elif op == "cut_marker":
            raise CutNow(marker_taken=True)
        elif op == "end":
            delivery.finish_speech_and_motion()
            raise Finished()
        elif op == "eof":
            raise Stop()
        else:
            raise Failed("unexpected message %r" % message)


def main():
    stop_flag = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop_flag.set())
    signal.signal(signal.SIGTERM, lambda *_: stop_flag.set())
    messages = queue.Queue()
    cuts = queue.Queue()
    why = []
    threading.Thread(target=read_messages, args=(messages, stop_flag, why, cuts),
                     daemon=True).start()
    try:
        delivery = Delivery(sys.argv[1], stop_flag, cuts)
    except (Lost, Failed) as error:
        emit("lost", message=str(error), delivered=None)
        sys.exit(4)
    emit("connected")
    interrupted = None
    failure = None
    try:
        run(delivery, messages)
    except Stop:
        interrupted = why[0] if why else "interrupted"
    except Lost as error:
        emit("lost", message=str(error), delivered=delivery.delivered())
        sys.exit(4)
    except Exception as error:  # a failed call or a bug: still stop the robot safely
        failure = "%s: %s" % (type(error).__name__, error)
    try:
        if interrupted or failure:
            delivery.interrupt()
        delivery.safe_stop()
    except Lost as error:
        emit("lost", message=str(error), delivered=delivery.delivered())
        sys.exit(4)
    except Exception as error:
        failure = failure or "the safe stop failed: %s" % error
    if failure:
        emit("error", message=failure, delivered=delivery.delivered())
        sys.exit(5)
    emit("done", interrupted=interrupted, delivered=delivery.delivered())


if __name__ == "__main__":
    main()
