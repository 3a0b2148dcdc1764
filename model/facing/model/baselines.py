"""The paper's Table I baselines on our split: HOG features + SVM, linear and Gaussian.

    facing baselines --out runs/baselines

Trained on the PETS train persons' crops (each box once, plus its mirror image with the
mirrored class), scored on the val persons with the same measures as the CNN.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from facing.core.config import ModelConfig
from facing.core.orientation import mirror_class
from facing.model.dataset import build_crop_set
from facing.model.evaluate import METRICS_HEADER, Evaluation, evaluate_probabilities, metrics_row, write_report
from facing.model.pets import load_labels, split_labels

# HOG on the crop upsampled to 64×64: 8-pixel cells, 16-pixel blocks, 9 orientation bins (Dalal & Triggs).
HOG = cv2.HOGDescriptor((64, 64), (16, 16), (8, 8), (8, 8), 9)


def hog_features(crops: NDArray[np.uint8]) -> NDArray[np.float32]:
    grey = [cv2.cvtColor(cv2.resize(c, (64, 64), interpolation=cv2.INTER_LINEAR), cv2.COLOR_RGB2GRAY) for c in crops]
    return np.stack([np.asarray(HOG.compute(g), dtype=np.float32).reshape(-1) for g in grey])


def one_hot(predicted: NDArray[np.int64]) -> NDArray[np.float64]:
    """SVMs give classes, not probabilities: a class centre is their continuous angle too."""
    return np.asarray(np.eye(8)[predicted], dtype=np.float64)


def run_baselines(out: Path) -> list[Evaluation]:
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC, LinearSVC

    config = ModelConfig()
    labels = load_labels()
    train = build_crop_set(split_labels(labels, "train"), config)
    val = build_crop_set(split_labels(labels, "val"), config)
    x_train = hog_features(np.concatenate([train.images, train.images[:, :, ::-1]]))
    y_train = np.concatenate([train.labels, mirror_class(train.labels)])
    x_val = hog_features(val.images)
    evaluations = []
    for name, classifier in (
        ("HOG + SVM (linear)", make_pipeline(StandardScaler(), LinearSVC(C=0.01, max_iter=5000))),
        ("HOG + SVM (Gaussian)", make_pipeline(StandardScaler(), SVC(C=3.0, kernel="rbf", gamma="scale"))),
    ):
        started = time.perf_counter()
        classifier.fit(x_train, y_train)
        train_top1 = float(np.mean(classifier.predict(x_train) == y_train))
        evaluation = evaluate_probabilities(name, one_hot(classifier.predict(x_val)), val)
        evaluation.metrics["train_top1"] = train_top1
        evaluation.metrics["seconds"] = round(time.perf_counter() - started, 1)
        write_report(evaluation, out / name.split("(")[1].rstrip(")").lower())
        evaluations.append(evaluation)
    (out / "baselines.md").write_text(METRICS_HEADER + "\n" + "\n".join(metrics_row(e) for e in evaluations) + "\n")
    (out / "baselines.json").write_text(json.dumps({e.name: e.metrics for e in evaluations}, indent=1))
    return evaluations


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="facing baselines", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("runs/baselines"))
    args = parser.parse_args(argv)
    run_baselines(args.out)
    print((args.out / "baselines.md").read_text())


if __name__ == "__main__":
    main()
