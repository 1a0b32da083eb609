#!/usr/bin/env python3
"""How much of a packed corpus's arm speed can the speech around each frame tell? (issue 48)

Usage: python3 scripts/speed_probe.py CORPUS.h5 [--seconds S] [--columns all|audio|text|act|all+act]

Reads the `corpus pack` HDF5 file (one group per clip: audio, text and gesture rows at the
gesture frame rate, act_frames, speaker_id). The columns read are the speech's (audio,
text or both), the frame-level act schedule alone, or both, so that what the speech adds to
what the act tells can be read off. The target is the arms' pose speed at each frame: the norm of
the frame-to-frame change of the 6D rotations of both arms, forearms and hands. Two predictors
read the standardised condition columns around the frame:

- a ridge regression on 21 frames (-10..+10) of the columns reduced to 48 principal components;
- a small convolutional net (three layers, dilations 1, 2 and 4, +-14 frames), trained for S
  seconds (default 150) on one thread.

Both are fitted on the train speakers (1 to 7) and scored on the dev speaker (8) as Pearson r
over frames; the test speakers (9 and 10) are never read. A control scores the net on each dev
clip's speed against the speech of the next dev clip. Needs numpy, h5py and torch.
"""

import argparse
import time

import h5py
import numpy as np
import torch

ARM_JOINTS = [9, 10, 11, 13, 14, 15]  # RightArm, RightForeArm, RightHand, LeftArm, ...
COLUMNS = {
    "all": ["audio", "text"],
    "audio": ["audio"],
    "text": ["text"],
    "act": ["act_frames"],
    "all+act": ["audio", "text", "act_frames"],
}


def load(path, columns):
    arm = np.concatenate([np.arange(6 * j, 6 * j + 6) for j in ARM_JOINTS])
    clips = {"train": [], "dev": []}
    with h5py.File(path, "r") as f:
        for key in sorted(f.keys(), key=int):
            g = f[key]
            speaker = int(g["speaker_id"][()])
            split = "train" if speaker <= 7 else "dev" if speaker == 8 else None
            if split is None:
                continue
            cond = np.concatenate([g[name][()] for name in COLUMNS[columns]], axis=1)
            gesture = g["gesture"][()][:, arm]
            speed = np.zeros(len(gesture), np.float32)
            speed[1:] = np.linalg.norm(np.diff(gesture, axis=0), axis=1)
            clips[split].append((cond.astype(np.float32), speed))
    return clips


def ridge(clips, mean, std, window=10, components=48):
    z = (np.concatenate([c for c, _ in clips["train"]]) - mean) / std
    components = min(components, z.shape[1])
    basis = np.linalg.svd(z[::7], full_matrices=False)[2][:components].T

    def design(split):
        xs, ys = [], []
        for cond, speed in clips[split]:
            p = ((cond - mean) / std) @ basis
            pad = np.zeros((window, components), np.float32)
            padded = np.concatenate([pad, p, pad])
            n = len(p)
            xs.append(np.concatenate([padded[k:k + n] for k in range(2 * window + 1)], axis=1))
            ys.append(speed)
        return np.concatenate(xs), np.concatenate(ys)

    xt, yt = design("train")
    xd, yd = design("dev")
    mx, my = xt.mean(0), yt.mean()
    a = xt - mx
    w = np.linalg.solve(a.T @ a + 1e3 * np.eye(a.shape[1]), a.T @ (yt - my))
    return np.corrcoef(a @ w, yt)[0, 1], np.corrcoef((xd - mx) @ w, yd)[0, 1]


def convolutional(clips, mean, std, seconds):
    torch.set_num_threads(1)
    torch.manual_seed(0)
    ys = np.concatenate([s for _, s in clips["train"]])
    ym, ysd = ys.mean(), ys.std()

    def tensor(c):
        return torch.from_numpy(((c - mean) / std).T.copy())[None]

    train = [(tensor(c), torch.from_numpy((s - ym) / ysd)[None, None]) for c, s in clips["train"]]
    dev = [(tensor(c), s) for c, s in clips["dev"]]
    width = train[0][0].shape[1]
    net = torch.nn.Sequential(
        torch.nn.Conv1d(width, 64, 5, padding=2), torch.nn.GELU(),
        torch.nn.Conv1d(64, 64, 5, padding=4, dilation=2), torch.nn.GELU(),
        torch.nn.Conv1d(64, 64, 5, padding=8, dilation=4), torch.nn.GELU(),
        torch.nn.Conv1d(64, 1, 1))
    optimiser = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=1e-4)

    def score(pairs):
        with torch.no_grad():
            p = np.concatenate([net(x)[0, 0].numpy() for x, _ in pairs])
        return np.corrcoef(p, np.concatenate([s for _, s in pairs]))[0, 1]

    rng = np.random.default_rng(0)
    start, epoch = time.time(), 0
    while time.time() - start < seconds:
        for i in rng.permutation(len(train)):
            x, y = train[i]
            loss = ((net(x) - y) ** 2).mean()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        epoch += 1
        print(f"  net, epoch {epoch} ({time.time() - start:.0f} s): dev r {score(dev):.3f}", flush=True)
    swapped = []
    for k, (x, s) in enumerate(dev):
        other = dev[(k + 1) % len(dev)][0]
        repeated = other.repeat(1, 1, -(-x.shape[2] // other.shape[2]))[:, :, : x.shape[2]]
        swapped.append((repeated, s))
    return score(dev), score(swapped)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("corpus")
    parser.add_argument("--seconds", type=float, default=150.0)
    parser.add_argument("--columns", choices=sorted(COLUMNS), default="all")
    args = parser.parse_args()
    clips = load(args.corpus, args.columns)
    allc = np.concatenate([c for c, _ in clips["train"]])
    mean, std = allc.mean(0), allc.std(0) + 1e-6
    print(f"{args.corpus}: {len(clips['train'])} train and {len(clips['dev'])} dev clips, "
          f"{allc.shape[1]} condition columns ({args.columns}); target: the arms' pose speed")
    r_train, r_dev = ridge(clips, mean, std)
    print(f"ridge on +-10 frames of {min(48, allc.shape[1])} components: train r {r_train:.3f}, dev r {r_dev:.3f}")
    own, swapped = convolutional(clips, mean, std, args.seconds)
    print(f"net on +-14 frames: dev r {own:.3f}; with another dev clip's speech: {swapped:.3f}")


if __name__ == "__main__":
    main()
