"""The local-occupancy predictor's inference, side by side: milliseconds per panorama at batch
1, 8, 32 and 128 of the bundled model run six ways, each one's speed-up on the eager model and
how far its probabilities lie from the eager model's on rendered panoramas.

    python scripts/bench_predictor.py [--mpp 0.3] [--batches 1,8,32,128] [--rounds 9] [--json]

The ways, every one from uint8 panoramas to float32 probabilities:

- ``eager``: :func:`cmn_taichi.perception.model.predict` on the checkpoint as loaded;
- ``bn-folded``: the batch norms folded into the convolutions before them, dropout removed;
- ``channels-last``: the eager model's weights laid out channels-last;
- ``prepared``: both, :func:`cmn_taichi.perception.inference.prepare` (what the loop runs
  without ONNX Runtime);
- ``compiled``: ``torch.compile`` (Inductor, weights frozen, dynamic batch) of the prepared
  model with its input normalisation; its compile time is reported;
- ``onnxruntime``: the prepared model with its normalisation exported by ``torch.onnx`` and run
  by ONNX Runtime, :class:`cmn_taichi.perception.inference.Predictor`'s way where
  ``onnxruntime`` and ``onnx`` are installed (what the loop then runs).

The panoramas are rendered at uniform poses of the house (the predictor's training
distribution). Each timing is the best of ``--rounds`` rounds, the ways interleaved in every
round, of about 64 panoramas (at least one batch) each: this machine is shared, and the best
round is the one least disturbed. Torch and ONNX Runtime get ``--threads`` threads each.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import time

import numpy as np

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")


def rendered_panoramas(house: str, mpp: float, count: int, seed: int) -> np.ndarray:
    """``count`` panoramas of ``house`` at uniform navigable poses, as the dataset samples them."""
    from cmn_taichi.perception.dataset import render_samples
    from cmn_taichi.sim.world import load_world

    world = load_world(house)
    samples = render_samples(world, world.coarse_map(mpp), count, np.random.default_rng(seed))
    return samples["panorama"]


def torch_way(model):
    from cmn_taichi.perception.model import predict

    return lambda panoramas: predict(model, panoramas)


def compiled_way(model):
    """``model`` with its normalisation and sigmoid compiled by Inductor for any batch."""
    import torch
    import torch._inductor.config

    from cmn_taichi.perception.model import to_input

    torch._inductor.config.freezing = True  # weights as constants: Inductor folds and packs them

    def forward(panoramas):
        return torch.sigmoid(model(to_input(panoramas)))

    compiled = torch.compile(forward, dynamic=True)

    @torch.inference_mode()
    def run(panoramas):
        return compiled(torch.from_numpy(panoramas)).numpy()

    for batch in (2, 1):  # compiles: any batch above 1, then batch 1 (Dynamo specialises it)
        run(np.zeros((batch, 4, 80, 80, 3), np.uint8))
    return run


def ways(checkpoint, skip: set[str]) -> tuple[dict, dict, dict]:
    """The ways to run, those that could not be made (name -> why), and seconds spent making."""
    import torch

    from cmn_taichi.perception.inference import (
        Predictor,
        fold_batch_norms,
        onnxruntime_available,
        prepare,
        remove_dropout,
    )

    eager = checkpoint.model.eval()
    folded = remove_dropout(fold_batch_norms(copy.deepcopy(eager)))
    made = {
        "eager": torch_way(eager),
        "bn-folded": torch_way(folded),
        "channels-last": torch_way(copy.deepcopy(eager).to(memory_format=torch.channels_last)),
        "prepared": torch_way(prepare(eager)),
    }
    missing: dict[str, str] = {}
    setup: dict[str, float] = {}
    for name, make in (
        ("compiled", lambda: compiled_way(prepare(eager))),
        ("onnxruntime", lambda: Predictor(eager, "onnxruntime")),
    ):
        if name in skip:
            missing[name] = "skipped (--skip)"
        elif name == "onnxruntime" and not onnxruntime_available():
            missing[name] = "not installed (pip install onnxruntime onnx)"
        else:
            start = time.perf_counter()
            try:
                made[name] = make()
            except Exception as exc:  # a compiler missing or failing: reported, not fatal
                missing[name] = f"failed: {type(exc).__name__}: {str(exc).splitlines()[0]}"
                continue
            setup[name] = time.perf_counter() - start
    return made, missing, setup


def bench(made: dict, panoramas: np.ndarray, batches: list[int], rounds: int) -> dict:
    """ms per panorama and the max abs difference from ``eager`` of every way at every batch."""
    import torch

    out: dict = {name: {"ms": {}, "max_abs_diff": 0.0} for name in made}
    for batch in batches:
        inputs = np.ascontiguousarray(panoramas[:batch])
        calls = max(1, 64 // batch)
        expected = made["eager"](inputs)
        for name, run in made.items():
            got = run(inputs)
            diff = float(np.abs(np.asarray(got, np.float32) - expected).max())
            out[name]["max_abs_diff"] = max(out[name]["max_abs_diff"], diff)
        best = dict.fromkeys(made, np.inf)
        with torch.inference_mode():
            for _ in range(rounds):
                for name, run in made.items():
                    start = time.perf_counter()
                    for _ in range(calls):
                        run(inputs)
                    best[name] = min(best[name], (time.perf_counter() - start) / calls)
        for name in made:
            out[name]["ms"][str(batch)] = 1e3 * best[name] / batch
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--house", default="test_00", help="a bundled house or a mesh file")
    parser.add_argument("--mpp", type=float, default=0.3)
    parser.add_argument("--model", default=None, help="checkpoint (default: the bundled one)")
    parser.add_argument("--batches", default="1,8,32,128")
    parser.add_argument("--rounds", type=int, default=9, help="timed rounds; the best counts")
    parser.add_argument("--threads", type=int, default=2, help="torch and ONNX Runtime threads")
    parser.add_argument("--skip", default="", help="ways not to run: compiled,onnxruntime")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()

    import torch

    from cmn_taichi.perception.checkpoint import for_map
    from cmn_taichi.runtime import init_taichi

    torch.set_num_threads(args.threads)
    init_taichi("cpu", num_threads=args.threads)
    batches = [int(b) for b in args.batches.split(",")]
    checkpoint = for_map(args.mpp, args.model)
    panoramas = rendered_panoramas(args.house, args.mpp, max(batches), args.seed)
    made, missing, setup = ways(checkpoint, set(filter(None, args.skip.split(","))))
    results = bench(made, panoramas, batches, args.rounds)
    report = {
        "house": args.house,
        "mpp": args.mpp,
        "model": str(checkpoint.path),
        "threads": args.threads,
        "ms_per_panorama": {name: r["ms"] for name, r in results.items()},
        "speedup": {
            name: {b: results["eager"]["ms"][b] / ms for b, ms in r["ms"].items()}
            for name, r in results.items()
        },
        "max_abs_diff": {name: r["max_abs_diff"] for name, r in results.items()},
        "setup_s": setup,
        "missing": missing,
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(
        f"predictor {checkpoint.path.name if checkpoint.path else ''}, {len(panoramas)} panoramas "
        f"of {args.house}, {args.threads} threads, best of {args.rounds}: ms per panorama "
        "(speed-up on eager)"
    )
    cells = [f"{'batch ' + b:>17}" for b in results["eager"]["ms"]]
    print(f"{'':14}" + "".join(cells) + f"{'max |p - eager|':>17}")
    for name, r in results.items():
        row = "".join(
            f"{ms:9.3f} ({report['speedup'][name][b]:4.2f}x)" for b, ms in r["ms"].items()
        )
        print(f"{name:14}{row}{r['max_abs_diff']:17.1e}")
    for name, seconds in report["setup_s"].items():
        what = "export and session" if name == "onnxruntime" else "compile (batch 2 and 1)"
        print(f"{name}: {what} {seconds:.1f} s")
    for name, why in missing.items():
        print(f"{name}: {why}")


if __name__ == "__main__":
    main()
