"""Response time of `rgvlmd play` against the loopback NAO stand-in (tests/interop/nao_standin.py).

Run by scripts/bench_play.sh, which builds the binary: python bench_play.py RGVLMD RUNS.

Two measures, each RUNS times per voice, every time from the stand-in's own timestamps:

- cold command: `rgvlmd play --text LINE`, from launching the command to the first streamed
  gesture window (a window with a key every frame) and to the first speech call (say or play).
  This includes the process start, loading the models, starting Python and the robot's move to
  the start posture.
- teaching turn: one `rgvlmd play --tutor --listen stdin` session, the robot ready and idle; each
  learner line is written to the command's standard input and timed from that moment to the
  first gesture key and the first word of the answer.

Prints each figure and the medians.
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
STANDIN = os.path.join(ROOT, "tests", "interop", "nao_standin.py")

# Lines a learner might say to a tutor; each is answered by a new turn (none is a backchannel
# the executive's rules answer with a nod or a look).
LINES = [
    "I think I finally get it, but that last fraction question was really hard.",
    "Why does the denominator stay the same when we add the fractions?",
    "This is so confusing, I have tried three times and it never works.",
    "Can you give me a harder one this time?",
    "I am not sure whether I should multiply the top and the bottom.",
]
SPEECH_CALLS = ("say", "play")


def start_standin(work, name):
    log = os.path.join(work, name + ".jsonl")
    standin = subprocess.Popen([sys.executable, STANDIN, log],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    while not os.path.exists(log + ".url"):
        time.sleep(0.02)
    time.sleep(0.5)
    with open(log + ".url") as f:
        return standin, log, f.read().strip()


def calls(log):
    """The stand-in's calls so far. It may be writing a line while this reads: a last line
    without its newline is left for the next read (parsing it half-written failed a run)."""
    with open(log) as f:
        text = f.read()
    complete = text[: text.rfind("\n") + 1]
    return [json.loads(line) for line in complete.splitlines() if line.strip()]


def is_gesture_window(call):
    """A streamed gesture window: angleInterpolation with a list of key times per joint (the
    start and finish moves give one time per joint)."""
    return (call["method"] == "angleInterpolation" and call["args"][2]
            and isinstance(call["args"][2][0], list))


def first_after(log, since, predicate, timeout=20.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        for c in calls(log):
            if c["time"] >= since and predicate(c):
                return c["time"] - since
        time.sleep(0.01)
    raise SystemExit("no such call reached the stand-in within %.0f s" % timeout)


def cold(rgvlmd, voice, work, run):
    standin, log, url = start_standin(work, "cold-%s-%d" % (voice, run))
    try:
        started = time.time()
        player = subprocess.Popen([rgvlmd, "play", "--text", LINES[0], "--voice", voice,
                                   "--robot", url], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)
        gesture = first_after(log, started, is_gesture_window)
        word = first_after(log, started, lambda c: c["method"] in SPEECH_CALLS)
        player.wait(timeout=60)
        return gesture, word
    finally:
        standin.kill()
        standin.wait()


def session(rgvlmd, voice, work):
    standin, log, url = start_standin(work, "session-%s" % voice)
    player = subprocess.Popen([rgvlmd, "play", "--tutor", "--listen", "stdin", "--voice", voice,
                               "--robot", url], stdin=subprocess.PIPE,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True, text=True)
    figures = []
    try:
        time.sleep(4.0)  # the robot reaches the start posture and waits
        for line in LINES:
            said = time.time()
            player.stdin.write(json.dumps({"kind": "learner", "text": line}) + "\n")
            player.stdin.flush()
            gesture = first_after(log, said, is_gesture_window)
            word = first_after(log, said, lambda c: c["method"] in SPEECH_CALLS)
            figures.append((gesture, word))
            time.sleep(7.0)  # the answer is over; the robot is idle again
        player.stdin.close()
        player.wait(timeout=60)
        return figures
    finally:
        if player.poll() is None:
            player.kill()
        standin.kill()
        standin.wait()


def main():
    rgvlmd, runs = sys.argv[1], int(sys.argv[2])
    work = tempfile.mkdtemp(prefix="bench-play-")
    for voice in ("project", "robot"):
        results = [cold(rgvlmd, voice, work, run) for run in range(runs)]
        for gesture, word in results:
            print("cold command, %s voice: first gesture window %.0f ms, first word %.0f ms "
                  "after the launch" % (voice, gesture * 1000, word * 1000))
        print("cold command, %s voice: median first gesture window %.0f ms, first word %.0f ms"
              % (voice, statistics.median(r[0] for r in results) * 1000,
                 statistics.median(r[1] for r in results) * 1000))
        results = []
        for _ in range(runs):
            results.extend(session(rgvlmd, voice, work))
        for gesture, word in results:
            print("teaching turn, %s voice: first gesture key %.0f ms, first word %.0f ms after "
                  "the learner's line" % (voice, gesture * 1000, word * 1000))
        print("teaching turn, %s voice: median first gesture key %.0f ms, first word %.0f ms "
              "(%d lines)" % (voice, statistics.median(r[0] for r in results) * 1000,
                              statistics.median(r[1] for r in results) * 1000, len(results)))


if __name__ == "__main__":
    main()
