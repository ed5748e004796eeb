#!/usr/bin/python3
# The appearance renderer's training step and its rendering, written in PyTorch, for
# bench/appearance_bench.cpp, which runs it in the same run as reenact's own and parses the JSON it
# prints on stdout. Mirrors appearance/vunet.cpp layer for layer, with the same module names in the
# same registration order, so the named parameter shapes can be compared one by one:
#   ResBlock  x + conv2(dropout(elu(conv1(elu(x)) [+ nin(elu(skip))])))
#   Encoder   stem 3x3; per scale `blocks` ResBlocks, then (but the last) a stride-2 3x3 on elu(h);
#             channels base * 2^i capped at max
#   VUNet     shape encoder (stickman), appearance encoder (image ++ stickman) with 1x1 heads
#             C -> 2C (mean, log sigma) on elu(feature) at the `latent_scales` coarsest scales,
#             decoder from the coarsest scale: 1x1 dec_in on [x, z] at the latent scales, ResBlocks
#             fed the shape skip, 3x3 up conv C_i -> 4 C_{i-1} on elu(x) + pixel shuffle; out 3x3 on
#             elu(x) -> tanh RGB (+ alpha logit)
# The step is the bench's (not the trainer's full objective): L1 of the composite over grey (as
# appearance/trainer.cpp forms it) + BCE of alpha + kl_weight * KL, backward, Adam. No perceptual
# term and no keypoint regressor.
#
#   MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_MMAP_MAX_=0 /usr/bin/python3 \
#     scripts/bench/appearance_step.py [--resolution 128] [--batch 8] [--threads 2] [--repeats 5]
#     [--warmup 1] [--render-repeats 20] [--channels-last 0] [--profile] [--profile-render FILE]
#     [--profile-step FILE]
# --profile prints torch.profiler's op table of one step on stderr (where the time goes).
import argparse
import json
import resource
import statistics
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


def conv(cin, cout, k, stride=1):
    return nn.Conv2d(cin, cout, k, stride=stride, padding=k // 2)


def channels(a, scale):
    c = a.base_channels
    for _ in range(scale):
        c = min(c * 2, a.max_channels)
    return c


def scales(a):
    n, r = 1, a.resolution
    while r > a.min_resolution:
        r //= 2
        n += 1
    return n


class ResBlock(nn.Module):
    def __init__(self, c, skip_channels, dropout):
        super().__init__()
        self.conv1 = conv(c, c, 3)
        self.conv2 = conv(c, c, 3)
        self.nin = conv(skip_channels, c, 1) if skip_channels > 0 else None
        self.dropout = dropout

    def forward(self, x, skip=None):
        h = self.conv1(F.elu(x))
        if self.nin is not None:
            h = h + self.nin(F.elu(skip))
        h = F.elu(h)
        if self.dropout > 0:
            h = F.dropout(h, self.dropout, training=self.training)
        return x + self.conv2(h)


class Encoder(nn.Module):
    def __init__(self, cin, a):
        super().__init__()
        self.n = scales(a)
        self.blocks_per_scale = a.blocks_per_scale
        self.add_module('stem', conv(cin, channels(a, 0), 3))
        for i in range(self.n):  # registration order as in EncoderImpl: blocks of a scale, then its down
            for b in range(a.blocks_per_scale):
                self.add_module(f'block{i}_{b}', ResBlock(channels(a, i), 0, a.dropout))
            if i + 1 < self.n:
                self.add_module(f'down{i}', conv(channels(a, i), channels(a, i + 1), 3, 2))

    def forward(self, x):  # x: [B, cin, R, R] -> n tensors [B, C_i, R / 2^i, R / 2^i]
        out, h = [], self.stem(x)
        for i in range(self.n):
            for b in range(self.blocks_per_scale):
                h = getattr(self, f'block{i}_{b}')(h)
            out.append(h)
            if i + 1 < self.n:
                h = getattr(self, f'down{i}')(F.elu(h))
        return out


class VUNet(nn.Module):
    def __init__(self, a):
        super().__init__()
        self.a, n, cs = a, scales(a), a.stickman_channels
        self.n = n
        self.shape = Encoder(cs, a)
        self.branch = a.appearance_branch
        if self.branch:
            self.appearance = Encoder(3 + cs, a)
            for k in range(a.latent_scales):
                c = channels(a, n - 1 - k)
                self.add_module(f'head{k}', conv(c, 2 * c, 1))
                self.add_module(f'dec_in{k}', conv(2 * c, c, 1))
        for i in range(n):
            c = channels(a, i)
            for b in range(a.blocks_per_scale):
                self.add_module(f'dec{i}_{b}', ResBlock(c, c, a.dropout))
            if i > 0:
                self.add_module(f'up{i}', conv(c, 4 * channels(a, i - 1), 3))
        self.add_module('out', conv(channels(a, 0), 4 if a.alpha else 3, 3))

    def encode(self, appearance, stickman):  # [B, 3, R, R], [B, Cs, R, R] -> (means, log sigmas), coarsest first
        if not self.branch:
            return [], []
        h = self.appearance(torch.cat([appearance, stickman], 1))
        mean, log_sigma = [], []
        for k in range(self.a.latent_scales):
            m, s = getattr(self, f'head{k}')(F.elu(h[self.n - 1 - k])).chunk(2, 1)
            mean.append(m)
            log_sigma.append(s)
        return mean, log_sigma

    def decode(self, stickman, z):  # [B, Cs, R, R], z coarsest first -> [B, 3 (+1), R, R]
        skips = self.shape(stickman)
        n, x = self.n, skips[-1]
        for i in range(n - 1, -1, -1):
            k = n - 1 - i
            if self.branch and k < self.a.latent_scales:
                x = getattr(self, f'dec_in{k}')(torch.cat([x, z[k]], 1))
            for b in range(self.a.blocks_per_scale):
                x = getattr(self, f'dec{i}_{b}')(x, skips[i])
            if i > 0:
                x = F.pixel_shuffle(getattr(self, f'up{i}')(F.elu(x)), 2)
        y = self.out(F.elu(x))
        rgb = torch.tanh(y[:, :3])
        return torch.cat([rgb, y[:, 3:4]], 1) if self.a.alpha else rgb


def sample(mean, log_sigma, stochastic):
    return [m + s.exp() * torch.randn_like(m) if stochastic else m for m, s in zip(mean, log_sigma)]


def kl(mean, log_sigma):  # [B] nats, KL(N(m, s^2) || N(0, 1)) summed over every dimension
    total = None
    for m, s in zip(mean, log_sigma):
        t = (0.5 * (m.pow(2) + (2 * s).exp() - 1) - s).flatten(1).sum(1)
        total = t if total is None else total + t
    return total


class Step:
    def __init__(self, a):
        self.a = a
        self.net = VUNet(a).train()
        self.opt = torch.optim.Adam(self.net.parameters(), lr=a.lr, betas=(a.beta1, a.beta2))
        B, R, cs = a.batch, a.resolution, a.stickman_channels
        self.appearance = torch.rand(B, 3, R, R) * 2 - 1
        self.appearance_stickman = torch.rand(B, cs, R, R)
        self.target = torch.rand(B, 3, R, R) * 2 - 1
        self.target_stickman = torch.rand(B, cs, R, R)
        self.mask = (torch.rand(B, 1, R, R) > 0.5).float()
        if a.channels_last:  # reenact's layout on AVX-512 CPUs (training.memory_format: auto)
            for k in ('appearance', 'appearance_stickman', 'target', 'target_stickman', 'mask'):
                setattr(self, k, getattr(self, k).contiguous(memory_format=torch.channels_last))
        self.last_loss = None

    def __call__(self):
        a = self.a
        self.opt.zero_grad()
        mean, log_sigma = self.net.encode(self.appearance, self.appearance_stickman)
        out = self.net.decode(self.target_stickman, sample(mean, log_sigma, True))
        rgb = (out[:, :3] + 1) / 2  # composites over grey, as appearance/trainer.cpp
        alpha = torch.sigmoid(out[:, 3:4]) if a.alpha else torch.ones_like(self.mask)
        pred = alpha * rgb + (1 - alpha) * 0.5
        truth = self.mask * (self.target + 1) / 2 + (1 - self.mask) * 0.5
        loss = (pred - truth).abs().mean()
        if a.alpha:
            loss = loss + F.binary_cross_entropy_with_logits(out[:, 3:4], self.mask)
        if self.net.branch:
            loss = loss + a.kl_weight * kl(mean, log_sigma).mean()
        loss.backward()
        self.opt.step()
        self.last_loss = loss.item()
        return self.last_loss


def median_ms(fn, warmup, repeats):
    for _ in range(warmup):
        fn()
    ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ms.append((time.perf_counter() - t0) * 1e3)
    return (statistics.median(ms) if ms else 0.0), ms


def conv_gmac(net, fn):
    """Multiply-accumulates of every convolution in one call of fn, per image, in 1e9."""
    total = [0]

    def hook(m, inputs, out):
        k = m.kernel_size[0] * m.kernel_size[1] * m.in_channels // m.groups
        total[0] += out[0].numel() * k  # out[0]: one image

    handles = [m.register_forward_hook(hook) for m in net.modules() if isinstance(m, nn.Conv2d)]
    with torch.no_grad():
        fn()
    for h in handles:
        h.remove()
    return total[0] / 1e9


def main():
    p = argparse.ArgumentParser()
    p.add_argument('--resolution', type=int, default=128)
    p.add_argument('--min-resolution', type=int, default=4)
    p.add_argument('--base-channels', type=int, default=32)
    p.add_argument('--max-channels', type=int, default=128)
    p.add_argument('--blocks-per-scale', type=int, default=2)
    p.add_argument('--latent-scales', type=int, default=2)
    p.add_argument('--dropout', type=float, default=0.05)
    p.add_argument('--appearance-branch', type=int, default=1)
    p.add_argument('--alpha', type=int, default=1)
    p.add_argument('--stickman-channels', type=int, default=3)
    p.add_argument('--batch', type=int, default=8)
    p.add_argument('--lr', type=float, default=5e-4)
    p.add_argument('--beta1', type=float, default=0.5)
    p.add_argument('--beta2', type=float, default=0.9)
    p.add_argument('--kl-weight', type=float, default=1e-3)
    p.add_argument('--threads', type=int, default=2)
    p.add_argument('--warmup', type=int, default=1)
    p.add_argument('--repeats', type=int, default=5)
    p.add_argument('--render-warmup', type=int, default=3)
    p.add_argument('--render-repeats', type=int, default=20)
    p.add_argument('--channels-last', type=int, default=0, help='1: the step on channels-last inputs (a fair layout check)')
    p.add_argument('--profile', action='store_true')
    p.add_argument('--profile-render', metavar='FILE', help='chrome trace of 3 more bf16 renders (bench/appearance_bench)')
    p.add_argument('--profile-step', metavar='FILE', help='chrome trace of one more training step (bench/appearance_bench)')
    a = p.parse_args()
    a.appearance_branch, a.alpha = bool(a.appearance_branch), bool(a.alpha)
    torch.manual_seed(0)
    torch.set_num_threads(a.threads)
    step = Step(a)
    net = step.net
    result = {'torch': torch.__version__, 'threads': torch.get_num_threads(),
              'params': sum(p.numel() for p in net.parameters()),
              'param_shapes': ';'.join(f'{k}:{"x".join(map(str, v.shape))}' for k, v in net.named_parameters())}
    med, ms = median_ms(step, a.warmup, a.repeats)
    result.update(train_ms=med, train_all_ms=ms, loss=step.last_loss)
    # ru_maxrss: KiB on Linux; after the training steps, as the C++ side reads it
    result['peak_rss_mb'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if a.profile_step:  # after the timed steps, as the C++ side
        with torch.autograd.profiler.profile() as prof:
            step()
        prof.export_chrome_trace(a.profile_step)
    if a.profile:
        from torch.profiler import profile, ProfilerActivity
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            step()
        print(prof.key_averages().table(sort_by='self_cpu_time_total', row_limit=30), file=sys.stderr)
    net.eval()
    with torch.no_grad():
        mean, log_sigma = net.encode(step.appearance[:1], step.appearance_stickman[:1])
        z = sample(mean, log_sigma, False)
        stickman = step.target_stickman[:1]

        def render():
            net.decode(stickman, z)
        result['render_ms'] = median_ms(render, a.render_warmup, a.render_repeats)[0]
        # reenact's bf16 path (appearance::bf16_copy, decode_bf16): weights and activations bf16, NHWC
        import copy
        bf16 = copy.deepcopy(net).to(torch.bfloat16).to(memory_format=torch.channels_last)

        def nhwc(t):
            return t.to(torch.bfloat16).contiguous(memory_format=torch.channels_last)
        b8 = min(8, step.target_stickman.shape[0])
        result['render_bf16_ms'] = median_ms(lambda: bf16.decode(nhwc(stickman), [nhwc(t) for t in z]).float(),
                                             a.render_warmup, a.render_repeats)[0]
        if a.profile_render:  # after the timed renders, as the C++ side
            with torch.autograd.profiler.profile() as prof:
                for _ in range(3):
                    bf16.decode(nhwc(stickman), [nhwc(t) for t in z]).float()
            prof.export_chrome_trace(a.profile_render)
        result['render_bf16_b8_ms'] = median_ms(
            lambda: bf16.decode(nhwc(step.target_stickman[:b8]), [nhwc(t.expand(b8, -1, -1, -1)) for t in z]).float(),
            1, max(1, a.render_repeats // 4))[0] / b8
    result['gmac_render'] = conv_gmac(net, render)
    result['gmac_train_forward'] = conv_gmac(
        net, lambda: net.decode(step.target_stickman[:1],
                                sample(*net.encode(step.appearance[:1], step.appearance_stickman[:1]), False)))
    print(json.dumps(result))


if __name__ == '__main__':
    main()
