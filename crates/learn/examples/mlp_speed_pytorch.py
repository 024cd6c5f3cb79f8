"""The PyTorch twin of mlp_speed.rs: the paper's network (input width 180, hidden
[100, 50], sigmoid, scalar linear output) on the CPU with two threads, timing
(a) one training step on a batch of 100 rows (forward, MSE + l2 * sum of squared weights,
backward, gradient-descent update at learning rate 0.1) and
(b) a forward pass over 10,000 rows (no autograd),
in float64 and float32, printing the median of many repetitions, on dense rows and on edge
rows (one factor of 5 consecutive features changes, the rest 0), as mlp_speed.rs.

    pip install torch
    python3 crates/learn/examples/mlp_speed_pytorch.py
"""

import time

import torch

WIDTH, BATCH, ROWS = 180, 100, 10_000
LR, L2 = 0.1, 1e-7


def median_s(warmup, reps, f):
    for _ in range(warmup):
        f()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    times.sort()
    return times[reps // 2]


def edge_rows(dense):
    """Row r keeps the 5 features of factor (7 r mod 36), the rest 0."""
    x = torch.zeros_like(dense)
    for r in range(dense.shape[0]):
        f = 5 * ((7 * r) % 36)
        x[r, f : f + 5] = dense[r, f : f + 5]
    return x


def bench(dtype):
    torch.manual_seed(0)
    net = torch.nn.Sequential(
        torch.nn.Linear(WIDTH, 100),
        torch.nn.Sigmoid(),
        torch.nn.Linear(100, 50),
        torch.nn.Sigmoid(),
        torch.nn.Linear(50, 1),
    ).to(dtype)
    weights = [m.weight for m in net if isinstance(m, torch.nn.Linear)]
    opt = torch.optim.SGD(net.parameters(), lr=LR)
    x_train = (torch.rand(BATCH, WIDTH, dtype=dtype) - 0.5) * 0.6
    y_train = (torch.rand(BATCH, 1, dtype=dtype) - 0.5) * 0.6
    x_pred = (torch.rand(ROWS, WIDTH, dtype=dtype) - 0.5) * 0.6
    edge_train, edge_pred = edge_rows(x_train), edge_rows(x_pred)

    def train_step(x=x_train):
        opt.zero_grad(set_to_none=False)
        pred = net(x)
        loss = torch.mean((pred - y_train) ** 2) + L2 * sum((w * w).sum() for w in weights)
        loss.backward()
        opt.step()
        return loss

    def forward(x=x_pred):
        with torch.inference_mode():
            return net(x)

    train = median_s(200, 2000, train_step)
    fwd = median_s(5, 100, forward)
    name = str(dtype).replace("torch.", "")
    print(f"PyTorch {torch.__version__}, {name}, {torch.get_num_threads()} threads")
    print(f"train step, batch {BATCH}:     median {train * 1e6:9.1f} µs")
    print(f"forward, {ROWS} rows:        median {fwd * 1e6:9.1f} µs")
    edge_train_s = median_s(200, 2000, lambda: train_step(edge_train))
    edge_fwd = median_s(5, 100, lambda: forward(edge_pred))
    print(f"edge rows: train step, batch {BATCH}: median {edge_train_s * 1e6:9.1f} µs")
    print(f"edge rows: forward, {ROWS} rows:    median {edge_fwd * 1e6:9.1f} µs")


if __name__ == "__main__":
    torch.set_num_threads(2)
    bench(torch.float64)
    bench(torch.float32)
