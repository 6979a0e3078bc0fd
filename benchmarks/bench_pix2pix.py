"""Pix2Pix speed (issue 4): one training iteration (a D and a G step, batch 1, 256 px, ngf 64, D70)
and generator images per second (eval, batch 1 and 8), with 2 CPU threads; on CUDA also AMP
iterations and images/s at batch 64.

The reference implementation measured on this machine: about 0.80 s per iteration and 0.10 s
per generated image. Run: python benchmarks/bench_pix2pix.py [--device cpu|cuda] [--threads 2]
"""

import argparse
import time

import torch
from torch import nn

from pix2grasp.generators.pix2pix.networks import define_D, define_G


def iteration_time(device, amp=False, size=256, iters=5, warmup=2, channels_last=False):
    G, D = define_G(size, 64).to(device), define_D(70, 64).to(device)
    if channels_last:
        G, D = G.to(memory_format=torch.channels_last), D.to(memory_format=torch.channels_last)
    opt_g = torch.optim.Adam(G.parameters(), 2e-4, betas=(0.5, 0.999))
    opt_d = torch.optim.Adam(D.parameters(), 2e-4, betas=(0.5, 0.999))
    bce, l1 = nn.BCEWithLogitsLoss(), nn.L1Loss()
    scaler = torch.amp.GradScaler("cuda", enabled=amp)
    a = torch.rand(1, 3, size, size, device=device) * 2 - 1
    b = torch.rand(1, 3, size, size, device=device) * 2 - 1
    times = []
    for k in range(warmup + iters):
        if device.type == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        with torch.autocast(device.type, enabled=amp):
            fake = G(a)
            opt_d.zero_grad()
            pf, pr = D(torch.cat([a, fake.detach()], 1)), D(torch.cat([a, b], 1))
            loss_d = 0.5 * (bce(pf, torch.zeros_like(pf)) + bce(pr, torch.ones_like(pr)))
        scaler.scale(loss_d).backward()
        scaler.step(opt_d)
        with torch.autocast(device.type, enabled=amp):
            opt_g.zero_grad()
            p = D(torch.cat([a, fake], 1))
            loss_g = bce(p, torch.ones_like(p)) + 100 * l1(fake, b)
        scaler.scale(loss_g).backward()
        scaler.step(opt_g)
        scaler.update()
        if device.type == "cuda":
            torch.cuda.synchronize()
        if k >= warmup:
            times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


@torch.no_grad()
def images_per_second(device, batch, size=256, repeats=5, amp=False):
    G = define_G(size, 64).to(device).eval()
    x = torch.rand(batch, 3, size, size, device=device) * 2 - 1
    for _ in range(2):
        G(x)
    if device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    for _ in range(repeats):
        with torch.autocast(device.type, enabled=amp):
            G(x)
    if device.type == "cuda":
        torch.cuda.synchronize()
    return batch * repeats / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    dev = torch.device(args.device)
    print(f"device {dev}, {torch.get_num_threads()} threads, torch {torch.__version__}")
    print(f"training iteration (batch 1, 256 px, ngf 64, D70): {iteration_time(dev):.3f} s   (reference ~0.80 s)")
    for b in (1, 8):
        ips = images_per_second(dev, b)
        print(f"generator eval, batch {b}: {ips:.1f} images/s = {1 / ips:.3f} s/image   (reference ~0.10 s/image)")
    if dev.type == "cuda":
        print(f"training iteration with AMP + channels-last: {iteration_time(dev, amp=True, channels_last=True):.4f} s")
        print(f"generator eval, batch 64, AMP: {images_per_second(dev, 64, amp=True):.0f} images/s")


if __name__ == "__main__":
    main()
