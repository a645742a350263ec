"""What a local-occupancy predictor must beat: the authors' score (accuracy) and occupied-pixel
IoU on a dataset of the trivial predictors, every pixel free and the training set's mean label.

    python -m cmn_taichi dataset --split train --mpp 0.3 --samples 2048 --out data/train_0.3
    python -m cmn_taichi dataset --split test --mpp 0.3 --samples 1024 --out data/test_0.3
    python scripts/trivial_predictors.py --train data/train_0.3 --test data/test_0.3 [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def labels_of(folder: str) -> tuple[dict, np.ndarray]:
    from cmn_taichi.perception.dataset import read_dataset

    manifest, load = read_dataset(folder)
    labels = np.concatenate([load(k)["label"] for k in range(len(manifest["shards"]))])
    return manifest, labels


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--train", required=True, help="a dataset folder of the train split")
    parser.add_argument("--test", required=True, help="a dataset folder to score on")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from cmn_taichi.errors import CmnError
    from cmn_taichi.filter.upsampling import upsample_labels
    from cmn_taichi.perception.labels import accuracy, occupied_iou, trivial_predictors

    try:
        train, train_labels = labels_of(args.train)
        test, test_labels = labels_of(args.test)
    except CmnError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if train["split"] != "train" or train["mpp"] != test["mpp"]:
        print("error: --train must be a train-split dataset at --test's MPP", file=sys.stderr)
        return 2
    truth = upsample_labels(test_labels)
    report = {"mpp": test["mpp"], "test_split": test["split"], "test_samples": len(truth)}
    for name, prediction in trivial_predictors(train_labels).items():
        report[name] = {
            "accuracy": float(accuracy(prediction[None], truth).mean()),
            "iou": occupied_iou(prediction[None], truth),
        }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"MPP {report['mpp']:g}, {report['test_samples']} {report['test_split']} samples:")
        for name in ("all free", "training mean"):
            r = report[name]
            print(f"  {name:14s} accuracy {100 * r['accuracy']:.1f}%  IoU {100 * r['iou']:.1f}%")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
