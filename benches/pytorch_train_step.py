"""The NGDF network's training step in PyTorch, for benches/train_step.rs to compare against.

Same network as ngdf::model::ngdf (7 + 768 inputs, 8 hidden layers of 512, or the LAYERSxWIDTH
of NGDF_BENCH_NET, ReLU, weight normalisation on all but the first, softplus), L1 loss, Adam;
prints one line per batch size: `batch <b> samples_per_s <x>`.
Usage: python pytorch_train_step.py THREADS SECONDS BATCH...
"""
import os
import sys
import time

try:
    import torch
    from torch import nn
    from torch.nn.utils import weight_norm
except ImportError as e:  # the bench reports the skip
    print(f"skip: PyTorch is not installed ({e}); run scripts/setup-torch.sh")
    sys.exit(0)


def network():
    depth, width = (int(v) for v in os.environ.get("NGDF_BENCH_NET", "8x512").split("x"))
    layers = [nn.Linear(7 + 768, width), nn.ReLU()]
    for _ in range(depth - 1):
        layers += [weight_norm(nn.Linear(width, width)), nn.ReLU()]
    layers += [weight_norm(nn.Linear(width, 5)), nn.Softplus()]
    return nn.Sequential(*layers)


def main():
    threads, seconds = int(sys.argv[1]), float(sys.argv[2])
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads")
    for m in (256, 1024):  # its GEMM rate, to set beside the gemm crate's
        a, b = torch.randn(m, 512), torch.randn(512, 512)
        for _ in range(5):
            a @ b
        calls, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / 4:
            a @ b
            calls += 1
        print(f"gemm {m} gflops {calls * 2 * m * 512 * 512 / (time.perf_counter() - start) / 1e9:.1f}")
    for batch in [int(b) for b in sys.argv[3:]]:
        net = network()
        opt = torch.optim.Adam(net.parameters(), lr=1e-4)
        x, y = torch.randn(batch, 775), torch.rand(batch, 5)
        for _ in range(5):  # warm-up
            opt.zero_grad()
            (net(x) - y).abs().mean().backward()
            opt.step()
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            opt.zero_grad()
            (net(x) - y).abs().mean().backward()
            opt.step()
            steps += 1
        print(f"batch {batch} samples_per_s {steps * batch / (time.perf_counter() - start):.1f}")


main()
