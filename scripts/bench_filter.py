"""Speed of the Bayes-filter kernels: Taichi against the authors' per-cell Python loop, the
vectorised NumPy reference and a PyTorch version, side by side in one run.

Two maps (a bundled house's coarse map at MPP 0.3, and a random 256 x 256 map), batches of 1 and
64 beliefs, the measurement likelihood (eq. 2) and the noisy transition (eq. 1). Every contender
gets the same inputs and 2 CPU threads; the printed numbers are best-of-N wall times and the
ratios between them. The per-cell loop is timed on one belief and taken as 64 times that for a
batch of 64 (running it would take minutes); that number is marked "extrapolated".

    python scripts/bench_filter.py [--mesh PATH] [--repeats 5] [--size 256] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import numpy as np  # noqa: E402

from cmn_taichi.actions import STEP  # noqa: E402
from cmn_taichi.filter import bayes  # noqa: E402

THREADS = 2
N = 3  # local occupancy grid side [cells]


# -- contenders -----------------------------------------------------------------------------


def loop_likelihood(local: np.ndarray, coarse_map: np.ndarray) -> np.ndarray:
    """The authors' style: a Python loop over every cell of the map."""
    rows, cols = coarse_map.shape
    half = local.shape[0] // 2
    out = np.zeros((rows, cols))
    for r in range(rows):
        for c in range(cols):
            if coarse_map[r, c]:
                continue
            crop = np.ones_like(local)
            for i in range(local.shape[0]):
                for j in range(local.shape[1]):
                    rr, cc = r + i - half, c + j - half
                    if 0 <= rr < rows and 0 <= cc < cols:
                        crop[i, j] = coarse_map[rr, cc]
            out[r, c] = 1.0 - np.abs(local - crop).sum() / local.size
    return out


def loop_transition(belief: np.ndarray, coarse_map: np.ndarray, heading: int, p: float):
    rows, cols = coarse_map.shape
    dr, dc = STEP[heading]
    out = np.zeros_like(belief)
    for r in range(rows):
        for c in range(cols):
            if coarse_map[r, c]:
                continue
            nr, nc = r + dr, c + dc
            if 0 <= nr < rows and 0 <= nc < cols and coarse_map[nr, nc] == 0:
                out[nr, nc] += p * belief[r, c]
                out[r, c] += (1 - p) * belief[r, c]
            else:
                out[r, c] += belief[r, c]
    return out


def numpy_likelihood(local, coarse_map):
    return np.stack([bayes.measurement_likelihood(x, coarse_map) for x in local])


def numpy_transition(belief, coarse_map, headings, p):
    return np.stack(
        [
            bayes.predictive_belief(b, coarse_map, h, q)
            for b, h, q in zip(belief, headings, p, strict=True)
        ]
    )


def torch_likelihood(torch, local, padded_map_unfolded, shape):
    """|m_hat - crop| summed over the n x n window of every cell, with unfold."""
    diff = (padded_map_unfolded[None] - local.reshape(local.shape[0], -1, 1)).abs().sum(1)
    return (1.0 - diff / local[0].numel()).reshape(local.shape[0], *shape)


def torch_transition(torch, belief, free, headings, p):
    out = torch.empty_like(belief)
    for h in range(4):
        sel = headings == h
        if not bool(sel.any()):
            continue
        dr, dc = (int(v) for v in STEP[h])
        next_free = torch.zeros_like(free)
        rows, cols = free.shape
        next_free[max(0, -dr) : rows - max(0, dr), max(0, -dc) : cols - max(0, dc)] = free[
            max(0, dr) : rows - max(0, -dr), max(0, dc) : cols - max(0, -dc)
        ]
        b, q = belief[sel], p[sel].view(-1, 1, 1)
        moving = q * b * next_free
        arrived = torch.zeros_like(b)
        arrived[:, max(0, dr) : rows - max(0, -dr), max(0, dc) : cols - max(0, -dc)] = moving[
            :, max(0, -dr) : rows - max(0, dr), max(0, -dc) : cols - max(0, dc)
        ]
        out[sel] = (b - moving + arrived) * free
    return out


# -- harness --------------------------------------------------------------------------------


def best_time(fn, repeats: int) -> float:
    fn()  # warm-up (JIT compilation for Taichi)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bench_map(name, coarse_map, repeats, ti, kernels, torch) -> dict:
    rows, cols = coarse_map.shape
    free = (coarse_map == 0).astype(np.float32)
    t_map = torch.from_numpy(coarse_map.astype(np.float32))
    unfolded = torch.nn.functional.unfold(
        torch.nn.functional.pad(t_map[None, None], (1, 1, 1, 1), value=1.0), N
    )[0]
    map_nd = ti.ndarray(ti.u8, coarse_map.shape)
    map_nd.from_numpy(coarse_map.astype(np.uint8))
    padded_nd = ti.ndarray(ti.u8, (rows + N - 1, cols + N - 1))
    padded_nd.from_numpy(np.pad(coarse_map.astype(np.uint8), N // 2, constant_values=1))
    belief1 = free / free.sum()
    loop = {
        "likelihood": best_time(lambda: loop_likelihood(np.zeros((N, N)), coarse_map), 1),
        "transition": best_time(lambda: loop_transition(belief1, coarse_map, 0, 0.5), 1),
    }
    report = {"map": name, "shape": [rows, cols]}
    for batch in (1, 64):
        context = (coarse_map, free, belief1, unfolded, map_nd, padded_nd, loop, repeats)
        report[f"batch_{batch}"] = bench_batch(batch, context, ti, kernels, torch)
    return report


def bench_batch(batch, context, ti, kernels, torch) -> dict:
    coarse_map, free, belief1, unfolded, map_nd, padded_nd, loop, repeats = context
    rows, cols = coarse_map.shape
    rng = np.random.default_rng(batch)
    local = (rng.random((batch, N, N)) < 0.4).astype(np.float32)
    belief = np.broadcast_to(belief1, (batch, rows, cols)).astype(np.float32)
    headings = rng.integers(0, 4, batch)
    p = rng.random(batch).astype(np.float32)
    out_nd = ti.ndarray(ti.f32, (batch, rows, cols))
    belief_nd = ti.ndarray(ti.f32, (batch, rows, cols))
    belief_nd.from_numpy(belief)
    d_row, d_col = STEP[headings, 0].astype(np.int32), STEP[headings, 1].astype(np.int32)
    t_local, t_belief = torch.from_numpy(local), torch.from_numpy(belief)
    t_free, t_head, t_p = torch.from_numpy(free), torch.from_numpy(headings), torch.from_numpy(p)

    def taichi_likelihood():
        kernels.measurement_likelihood(local, padded_nd, out_nd)
        ti.sync()
        return out_nd

    def taichi_transition():
        kernels.noisy_transition(belief_nd, out_nd, map_nd, d_row, d_col, p)
        ti.sync()
        return out_nd

    contenders = {
        "likelihood": {
            "numpy": lambda: numpy_likelihood(local, coarse_map),
            "torch": lambda: torch_likelihood(torch, t_local, unfolded, (rows, cols)),
            "taichi": taichi_likelihood,
        },
        "transition": {
            "numpy": lambda: numpy_transition(belief, coarse_map, headings, p),
            "torch": lambda: torch_transition(torch, t_belief, t_free, t_head, t_p),
            "taichi": taichi_transition,
        },
    }
    # every implementation must give the reference's numbers before it is timed
    for kernel, fns in contenders.items():
        expected = fns["numpy"]()
        for fn in (fns["torch"], fns["taichi"]):
            out = fn()
            out = out.to_numpy() if hasattr(out, "to_numpy") else out.numpy()
            np.testing.assert_allclose(out * free, expected, atol=1e-5, err_msg=kernel)
    timings = {}
    for kernel, fns in contenders.items():
        timings[kernel] = {"loop": loop[kernel] * batch}
        timings[kernel].update({name: best_time(fn, repeats) for name, fn in fns.items()})
    return timings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mesh", default=None, help="house for the small map (default test_00)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--size", type=int, default=256, help="side of the random map")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    import torch

    from cmn_taichi.runtime import init_taichi
    from cmn_taichi.sim.world import load_world

    torch.set_num_threads(THREADS)
    init_taichi("cpu", num_threads=THREADS)
    import taichi as ti

    from cmn_taichi.filter import kernels

    world = load_world(args.mesh)
    rng = np.random.default_rng(1)
    large = (rng.random((args.size, args.size)) < 0.3).astype(np.uint8)
    reports = [
        bench_map(
            f"{world.name} MPP 0.3", world.coarse_map(0.3).grid, args.repeats, ti, kernels, torch
        ),
        bench_map(f"random {args.size} x {args.size}", large, args.repeats, ti, kernels, torch),
    ]
    big64 = reports[1]["batch_64"]["likelihood"]
    big1 = reports[1]["batch_1"]["likelihood"]
    summary = {
        "threads": THREADS,
        "maps": reports,
        "speedup_vs_loop": big1["loop"] / big1["taichi"],
        "speedup_vs_numpy_b64": big64["numpy"] / big64["taichi"],
        "speedup_vs_torch_b64": big64["torch"] / big64["taichi"],
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return
    for report in reports:
        print(f"\n{report['map']} ({report['shape'][0]} x {report['shape'][1]} cells)")
        for batch in (1, 64):
            for kernel, times in report[f"batch_{batch}"].items():
                t = times["taichi"]
                cells = "  ".join(
                    f"{name} {1e3 * times[name]:9.3f} ms ({times[name] / t:7.1f} x)"
                    for name in ("loop", "numpy", "torch")
                )
                note = " (loop extrapolated)" if batch > 1 else ""
                print(f"  B={batch:<3} {kernel:<10} taichi {1e3 * t:8.3f} ms | {cells}{note}")
    print(
        f"\nlikelihood, {args.size} x {args.size}: Taichi is {summary['speedup_vs_loop']:.0f} x "
        f"the per-cell loop (batch 1), {summary['speedup_vs_numpy_b64']:.1f} x NumPy and "
        f"{summary['speedup_vs_torch_b64']:.1f} x PyTorch (batch 64), {THREADS} threads each"
    )


if __name__ == "__main__":
    main()
