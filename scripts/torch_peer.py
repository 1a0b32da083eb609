"""The PyTorch peer of `rgvlmd motion bench`: a denoiser of the default RAPID-Motion model's
shape, sampled the way the Rust kernel samples it, so that the two can be timed side by side.

Shape (306,147 parameters; the default model has 306,667, the 520 more being its auxiliary act
head, which sampling does not run): d 64, 4 heads, 4 pre-norm blocks of self-attention, cross-
attention to the speech tokens within +-15 frames and a GELU feed-forward of 256; motion and
seed channel in (199 columns), speech in (160), the act signal (clip and frame embeddings of
8 acts) added before every block, a step embedding, 99 columns out. A 4 s clip after a 1 s
seed is 150 frames; 10 DDIM steps with classifier-free guidance, the two branches as one batch
of 2 (the act signal only in the first); the speech keys and values are computed once per clip,
as the kernel does. Weights are random: the arithmetic, not the values, is timed.

Usage: python scripts/torch_peer.py [--threads 2] [--runs 21] [--steps 10]
(needs `pip install torch`; prints the median wall time per clip.)
"""

import argparse
import math
import statistics
import time

import torch
from torch import nn
from torch.nn import functional as F

D, HEADS, LAYERS, FF, WINDOW = 64, 4, 4, 256, 15
GESTURE, CONDITION, ACTS = 99, 160, 8
SEED_FRAMES, LENGTH = 30, 120


def sinusoid(positions, d):
    """The transformer's sinusoidal embedding of each position, `len x d`."""
    half = d // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half) / half)
    angles = positions[:, None] * freqs[None, :]
    return torch.cat([angles.sin(), angles.cos()], dim=1)


class Attention(nn.Module):
    """Multi-head attention with separate query, key, value and output projections."""

    def __init__(self):
        super().__init__()
        self.query, self.key, self.value, self.output = (nn.Linear(D, D) for _ in range(4))

    def heads(self, x):
        b, n, _ = x.shape
        return x.view(b, n, HEADS, D // HEADS).transpose(1, 2)

    def forward(self, x, keys, values, mask=None):
        q = self.heads(self.query(x))
        out = F.scaled_dot_product_attention(q, keys, values, attn_mask=mask)
        b, _, n, _ = out.shape
        return self.output(out.transpose(1, 2).reshape(b, n, D))


class Block(nn.Module):
    """A pre-norm block: self-attention, windowed cross-attention, feed-forward."""

    def __init__(self):
        super().__init__()
        self.self_norm, self.cross_norm, self.ff_norm = (nn.LayerNorm(D) for _ in range(3))
        self.self_attention, self.cross_attention = Attention(), Attention()
        self.ff_in, self.ff_out = nn.Linear(D, FF), nn.Linear(FF, D)

    def forward(self, h, speech, mask):
        x = self.self_norm(h)
        a = self.self_attention
        h = h + a(x, a.heads(a.key(x)), a.heads(a.value(x)))
        h = h + self.cross_attention(self.cross_norm(h), *speech, mask=mask)
        return h + self.ff_out(F.gelu(self.ff_in(self.ff_norm(h))))


class Denoiser(nn.Module):
    """The default model's denoiser, for sampling."""

    def __init__(self):
        super().__init__()
        self.motion_in = nn.Linear(2 * GESTURE + 1, D)
        self.condition_in = nn.Linear(CONDITION, D)
        self.time_hidden, self.time_out = nn.Linear(D, D), nn.Linear(D, D)
        self.act_clip, self.act_frame = nn.Linear(ACTS, D), nn.Linear(ACTS, D)
        self.blocks = nn.ModuleList(Block() for _ in range(LAYERS))
        self.out_norm, self.out = nn.LayerNorm(D), nn.Linear(D, GESTURE)

    def speech_cache(self, condition):
        """Per block, the speech tokens' keys and values (computed once per clip)."""
        n = condition.shape[1]
        tokens = self.condition_in(condition) + sinusoid(torch.arange(n, dtype=torch.float32), D)
        return [
            (b.cross_attention.heads(b.cross_attention.key(tokens)),
             b.cross_attention.heads(b.cross_attention.value(tokens)))
            for b in self.blocks
        ]

    def forward(self, motion_and_seed, step, cross, mask, act):
        n = motion_and_seed.shape[1]
        time_embedding = self.time_out(F.silu(self.time_hidden(sinusoid(torch.tensor([float(step)]), D))))
        h = self.motion_in(motion_and_seed) + sinusoid(torch.arange(n, dtype=torch.float32), D) + time_embedding
        for block, speech in zip(self.blocks, cross):
            h = h + act
            h = block(h, speech, mask)
        return self.out(self.out_norm(h))


def window_mask(n):
    """The additive cross-attention mask: frame t sees speech tokens t - W to t + W."""
    t = torch.arange(n)
    inside = (t[:, None] - t[None, :]).abs() <= WINDOW
    return torch.where(inside, 0.0, float("-inf"))


def alpha_bar(steps=1000, s=0.008):
    """The cosine schedule's cumulative signal level per training step."""
    f = lambda t: math.cos((t / steps + s) / (1 + s) * math.pi / 2) ** 2
    levels, acc = [], 1.0
    for t in range(1, steps + 1):
        acc *= 1 - min(max(1 - f(t) / f(t - 1), 0.0), 0.999)
        levels.append(acc)
    return levels


def sample(net, levels, steps, guidance=2.5):
    """One 4 s clip: 10 DDIM steps (x0 prediction), guidance as a batch of two."""
    n = SEED_FRAMES + LENGTH
    condition = torch.randn(1, n, CONDITION).expand(2, n, CONDITION)
    cross = net.speech_cache(condition)
    mask = window_mask(n)
    clip = torch.zeros(1, ACTS)
    clip[0, 2] = 1.0
    frames = torch.zeros(n, ACTS)
    frames[:, 2] = 1.0
    signal = 1.5 * net.act_clip(clip) + 1.5 * net.act_frame(frames)
    act = torch.stack([signal, torch.zeros_like(signal)])
    seed = torch.zeros(n, GESTURE + 1)
    seed[:SEED_FRAMES, GESTURE] = 1.0
    x = torch.randn(n, GESTURE)
    schedule = [round(1000 - i * 1000 / steps) for i in range(steps)]
    for i, t in enumerate(schedule):
        inputs = torch.cat([x, seed], dim=1).expand(2, n, 2 * GESTURE + 1)
        cond, uncond = net(inputs, t, cross, mask, act)
        x0 = uncond + guidance * (cond - uncond)
        a, a_next = levels[t - 1], (levels[schedule[i + 1] - 1] if i + 1 < steps else 1.0)
        eps = (x - math.sqrt(a) * x0) / math.sqrt(1 - a)
        x = math.sqrt(a_next) * x0 + math.sqrt(1 - a_next) * eps
    return x


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--runs", type=int, default=21)
    parser.add_argument("--steps", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    net = Denoiser().eval()
    levels = alpha_bar()
    parameters = sum(p.numel() for p in net.parameters())
    with torch.inference_mode():
        for _ in range(3):
            sample(net, levels, args.steps)
        times = []
        for _ in range(args.runs):
            started = time.perf_counter()
            sample(net, levels, args.steps)
            times.append(time.perf_counter() - started)
    print(
        f"PyTorch {torch.__version__} peer ({parameters} parameters, {args.threads} threads): "
        f"{args.steps} DDIM steps with guidance as a batch of 2 for a 4 s clip, "
        f"median of {args.runs}: {1000 * statistics.median(times):.1f} ms"
    )


if __name__ == "__main__":
    main()
