"""The PyTorch peer of `rgvlmd motion bench --train`: one training step of the shipped RAPID-Motion
config (assets/config/rapid_motion.toml) in PyTorch, so that the Rust training kernel can be
timed against it on the same machine.

The step is the one `rgvlmd motion train` takes: a batch of 16 windows of 30 seed + 120 frames,
the denoiser of `torch_peer.py` (d 64, 4 heads, 4 blocks, ff 256, cross-attention within +-15
frames) with the additive act signal before every block and the auxiliary act head on the pooled
latent of block 1, an x0 target, the reconstruction loss on the frames after the seed, the
velocity loss (weight 1) and the act cross-entropy (weight 0.1), backward, gradient clipping to
norm 1 per parameter tensor (as burn clips), AdamW (lr 1e-3, weight decay 1e-4, eps 1e-5) and
the EMA update. Data are random: the arithmetic, not the values, is timed.

Usage: python scripts/torch_train_peer.py [--threads 2] [--runs 21]
(needs `pip install torch`; prints the median wall time per step.)
"""

import argparse
import copy
import statistics
import time

import torch
from torch import nn
from torch.nn import functional as F

from torch_peer import ACTS, CONDITION, D, GESTURE, LAYERS, LENGTH, SEED_FRAMES, Denoiser, sinusoid, window_mask

BATCH = 16


class TrainedDenoiser(Denoiser):
    """The sampling peer's network with the act head the training loss reads."""

    def __init__(self):
        super().__init__()
        self.act_head = nn.Linear(D, ACTS)

    def forward_train(self, motion_and_seed, steps, condition, mask, act):
        b, n, _ = motion_and_seed.shape
        time_embedding = self.time_out(F.silu(self.time_hidden(sinusoid(steps, D))))[:, None, :]
        position = sinusoid(torch.arange(n, dtype=torch.float32), D)
        tokens = self.condition_in(condition) + position
        h = self.motion_in(motion_and_seed) + position + time_embedding
        logits = None
        for i, block in enumerate(self.blocks):
            cross = block.cross_attention
            speech = (cross.heads(cross.key(tokens)), cross.heads(cross.value(tokens)))
            h = block(h + act, speech, mask)
            if i == (LAYERS - 1) // 2:
                logits = self.act_head(h[:, SEED_FRAMES:].mean(dim=1))
        return self.out(self.out_norm(h)), logits


def batch():
    """A random batch in the shipped corpus's layout."""
    n = SEED_FRAMES + LENGTH
    motion = torch.randn(BATCH, n, GESTURE)
    seed = torch.zeros(BATCH, n, GESTURE + 1)
    seed[:, :SEED_FRAMES, :GESTURE] = motion[:, :SEED_FRAMES]
    seed[:, :SEED_FRAMES, GESTURE] = 1.0
    acts = torch.arange(BATCH) % ACTS
    clip = F.one_hot(acts, ACTS).float()
    return {
        "input": torch.cat([motion, seed], dim=2),
        "steps": torch.randint(1, 1000, (BATCH,)).float(),
        "condition": torch.randn(BATCH, n, CONDITION),
        "clip": clip,
        "frames": clip[:, None, :].expand(BATCH, n, ACTS),
        "acts": acts,
        "target": torch.randn(BATCH, n, GESTURE),
    }


def step(net, ema, optimizer, data, mask):
    """One training step: forward, the three losses, backward, clipping, AdamW, EMA."""
    act = net.act_clip(data["clip"])[:, None, :] + net.act_frame(data["frames"])
    prediction, logits = net.forward_train(data["input"], data["steps"], data["condition"], mask, act)
    live, target = prediction[:, SEED_FRAMES:], data["target"][:, SEED_FRAMES:]
    reconstruction = F.mse_loss(live, target)
    velocity = F.mse_loss(live[:, 1:] - live[:, :-1], target[:, 1:] - target[:, :-1])
    loss = reconstruction + velocity + 0.1 * F.cross_entropy(logits, data["acts"])
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    for p in net.parameters():
        torch.nn.utils.clip_grad_norm_([p], 1.0)
    optimizer.step()
    with torch.no_grad():
        for e, p in zip(ema.parameters(), net.parameters()):
            e.mul_(0.995).add_(p, alpha=0.005)
    return loss.item()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--runs", type=int, default=21)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    net = TrainedDenoiser()
    ema = copy.deepcopy(net)
    optimizer = torch.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-4, eps=1e-5)
    mask = window_mask(SEED_FRAMES + LENGTH)
    data = batch()
    for _ in range(3):
        step(net, ema, optimizer, data, mask)
    times = []
    for _ in range(args.runs):
        started = time.perf_counter()
        step(net, ema, optimizer, data, mask)
        times.append(time.perf_counter() - started)
    parameters = sum(p.numel() for p in net.parameters())
    print(
        f"PyTorch {torch.__version__} training peer ({parameters} parameters, {args.threads} threads): "
        f"batch {BATCH} of {SEED_FRAMES}+{LENGTH} frames, median of {args.runs}: "
        f"{1000 * statistics.median(times):.1f} ms a step"
    )


if __name__ == "__main__":
    main()
