#!/usr/bin/python3
# The behavior model's training iteration and its encode + decode, written in PyTorch, for
# bench/behavior_bench.cpp, which runs it in the same run as reenact's own and parses the JSON it
# prints on stdout. Mirrors behavior/behavior_net.cpp and detail::train_step (behavior/trainer.cpp)
# op for op: LSTM encoder -> (mu, log sigma) heads; LSTMCell decoder with h = c = z, residual
# velocities, no teacher forcing; posture MLP on mu ++ one-hot frame embedding; per iteration
# `posture_steps` Adam steps of psi on mu.detach(), then 2.5 MSE + g_KL KL - g_C sum min(L_psi, c),
# Adam on encoder + decoder only, psi's gradients zeroed, the dual step.
#
#   MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_MMAP_MAX_=0 /usr/bin/python3 \
#     scripts/bench/behavior_step.py [--latent 1024] [--repeats 10] [--warmup 3] [--threads 2]
#     [--infer-latents 1024,256] [--infer-threads 1,2] [--infer-repeats 20] [--profile]
# --profile prints torch.profiler's op table of one iteration on stderr (where the time goes).
import argparse
import json
import statistics
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


class BehaviorNet(nn.Module):
    def __init__(self, pose_dim, latent):
        super().__init__()
        self.encoder = nn.LSTM(pose_dim, latent, batch_first=True)
        self.mu = nn.Linear(latent, latent)
        self.logstd = nn.Linear(latent, latent)
        self.decoder = nn.LSTMCell(pose_dim, latent)
        self.velocity = nn.Linear(latent, pose_dim)

    def encode(self, poses):
        _, (h, _) = self.encoder(poses)
        h = h[0]
        return self.mu(h), self.logstd(h)

    def decode(self, z, start, steps):
        h, c, x = z, z, start
        out = []
        for _ in range(steps):
            h, c = self.decoder(x, (h, c))
            x = x + self.velocity(h)
            out.append(x)
        return torch.stack(out, 1)


class PostureModel(nn.Module):
    def __init__(self, latent, hidden, seq_len, embed, pose_dim):
        super().__init__()
        layers, d = [], latent
        for w in hidden:
            layers += [nn.Linear(d, w), nn.ReLU()]
            d = w
        self.latent_mlp = nn.Sequential(*layers)
        self.frame_mlp = nn.Sequential(nn.Linear(seq_len, embed), nn.ReLU())
        self.head = nn.Linear(d + embed, pose_dim)
        self.seq_len = seq_len

    def forward(self, mu, frame):
        onehot = F.one_hot(frame, self.seq_len).to(mu.dtype)
        return self.head(torch.cat([self.latent_mlp(mu), self.frame_mlp(onehot)], 1))


def kl_standard_normal(mu, logstd):
    return (-logstd + 0.5 * (torch.exp(2.0 * logstd) + mu * mu) - 0.5).sum(1)


class Trainer:
    def __init__(self, a):
        self.a = a
        self.net = BehaviorNet(a.pose_dim, a.latent)
        self.posture = PostureModel(a.latent, a.posture_hidden, a.seq_len, a.embed, a.pose_dim)
        self.opt_vae = torch.optim.Adam(self.net.parameters(), lr=a.lr)
        self.opt_psi = torch.optim.Adam(self.posture.parameters(), lr=a.posture_lr)
        self.gamma_kl = 0.0

    def step(self, x):
        a, T, B = self.a, self.a.seq_len, x.size(0)
        encoded = x[:, :T]
        mu, logstd = self.net.encode(encoded)
        mu_fixed = mu.detach()
        psi_mse = 0.0
        for _ in range(a.posture_steps):
            t = torch.randint(0, T, (B,))
            l = F.mse_loss(self.posture(mu_fixed, t), encoded[torch.arange(B), t])
            self.opt_psi.zero_grad()
            l.backward()
            self.opt_psi.step()
            psi_mse += l.item() / a.posture_steps
        z = mu + torch.exp(logstd) * torch.randn_like(mu)
        xhat = self.net.decode(z, x[:, 0], T)
        rec = F.mse_loss(xhat, x[:, 1:T + 1])
        kl = kl_standard_normal(mu, logstd).mean()
        loss = a.rec_weight * rec + self.gamma_kl * kl
        t = torch.randint(0, T, (B,))
        l_psi = F.mse_loss(self.posture(mu, t), encoded[torch.arange(B), t])
        for c in a.clamps:
            loss = loss - a.gamma_c * torch.clamp_max(l_psi, c)
        self.opt_vae.zero_grad()
        loss.backward()
        self.opt_vae.step()
        self.posture.zero_grad()
        kl_value = kl.item()
        self.gamma_kl = max(0.0, self.gamma_kl - a.dual_lr * (a.budget - kl_value))
        return loss.item(), rec.item(), kl_value, psi_mse


def median_ms(fn, warmup, repeats):
    for _ in range(warmup):
        fn()
    ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ms.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(ms), ms


def count(module):
    return sum(p.numel() for p in module.parameters())


def main():
    p = argparse.ArgumentParser()
    p.add_argument('--pose-dim', type=int, default=51)
    p.add_argument('--latent', type=int, default=1024)
    p.add_argument('--seq-len', type=int, default=50)
    p.add_argument('--posture-hidden', default='1024,512,256')
    p.add_argument('--embed', type=int, default=128)
    p.add_argument('--batch', type=int, default=64)
    p.add_argument('--posture-steps', type=int, default=5)
    p.add_argument('--lr', type=float, default=1e-4)
    p.add_argument('--posture-lr', type=float, default=1e-4)
    p.add_argument('--rec-weight', type=float, default=2.5)
    p.add_argument('--gamma-c', type=float, default=0.01)
    p.add_argument('--clamps', default='0.45,0.70')
    p.add_argument('--dual-lr', type=float, default=1e-5)
    p.add_argument('--budget', type=float, default=100.0)
    p.add_argument('--repeats', type=int, default=10)
    p.add_argument('--warmup', type=int, default=3)
    p.add_argument('--threads', type=int, default=2)
    p.add_argument('--infer-latents', default='1024,256')
    p.add_argument('--infer-threads', default='1,2')
    p.add_argument('--infer-repeats', type=int, default=20)
    p.add_argument('--profile', action='store_true')
    a = p.parse_args()
    a.posture_hidden = [int(v) for v in a.posture_hidden.split(',')]
    a.clamps = [float(v) for v in a.clamps.split(',')]
    torch.manual_seed(0)
    torch.set_num_threads(a.threads)
    result = {'torch': torch.__version__, 'threads': a.threads}
    if a.repeats > 0:
        tr = Trainer(a)
        x = torch.randn(a.batch, a.seq_len + 1, a.pose_dim)
        med, ms = median_ms(lambda: tr.step(x), a.warmup, a.repeats)
        result.update(params_net=count(tr.net), params_posture=count(tr.posture), train_ms=med, train_all_ms=ms)
        if a.profile:
            from torch.profiler import profile, ProfilerActivity
            with profile(activities=[ProfilerActivity.CPU]) as prof:
                tr.step(x)
            print(prof.key_averages().table(sort_by='self_cpu_time_total', row_limit=30), file=sys.stderr)
    infer = {}
    for latent in [int(v) for v in a.infer_latents.split(',') if v]:
        torch.manual_seed(0)
        net = BehaviorNet(a.pose_dim, latent).eval()
        w = torch.randn(1, a.seq_len, a.pose_dim)

        def once():
            with torch.no_grad():
                mu, _ = net.encode(w)
                net.decode(mu, w[:, 0], a.seq_len)
        infer[str(latent)] = {}
        for th in [int(v) for v in a.infer_threads.split(',') if v]:
            torch.set_num_threads(th)
            infer[str(latent)][str(th)] = median_ms(once, 5, a.infer_repeats)[0]
        torch.set_num_threads(a.threads)
    result['infer_ms'] = infer
    print(json.dumps(result))


if __name__ == '__main__':
    main()
