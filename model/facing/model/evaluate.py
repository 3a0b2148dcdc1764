"""Evaluate a model on the PETS09-S2L1 val persons, as the paper's tables do.

    facing eval service/facing/service/models/orientation.onnx --out runs/eval      # the shipped ONNX file
    facing eval runs/paper/checkpoint.pt --out runs/eval-paper      # a training checkpoint

Writes ``metrics.json``, ``report.md`` (top-1, within one class, mean absolute error of the
class centre and of the continuous angle, per-class recall, the confusion matrix with rows
labels and columns predictions as the paper's Table II) and ``confusion.png``.
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facing.core.classifier import OrientationClassifier
from facing.core.crop import to_network_input
from facing.core.metrics import confusion_matrix, orientation_metrics
from facing.core.onnx_sessions import OnnxOptions
from facing.model.dataset import CropSet, build_crop_set
from facing.model.pets import load_labels, split_labels

CLASS_NAMES = [f"{45 * k}°" for k in range(8)]


@dataclass(frozen=True)
class Evaluation:
    name: str
    metrics: dict[str, Any]
    confusion: NDArray[np.int64]

    @property
    def recall(self) -> NDArray[np.float64]:
        return np.asarray(self.confusion.diagonal() / np.maximum(self.confusion.sum(axis=1), 1), dtype=np.float64)


def evaluate_probabilities(name: str, probabilities: NDArray[np.floating], crops: CropSet) -> Evaluation:
    metrics = orientation_metrics(probabilities, crops.labels, crops.theta_deg).as_dict()
    return Evaluation(name, metrics, confusion_matrix(np.argmax(probabilities, axis=1), crops.labels))


def model_probabilities(path: Path, split: str = "val") -> tuple[NDArray[np.float32], CropSet]:
    """Probabilities of an ONNX file (ONNX Runtime) or a checkpoint (torch) on a PETS split."""
    if path.suffix == ".onnx":
        # The service's own classifier: what the evaluation measures is what the service runs.
        classifier = OrientationClassifier.load(path, OnnxOptions(threads=os.cpu_count() or 1))
        crops = build_crop_set(split_labels(load_labels(), split), classifier.config)  # type: ignore[arg-type]
        return classifier.classify(crops.images), crops
    from facing.model.net import load_checkpoint
    from facing.model.train import predict_probabilities

    net, config, _ = load_checkpoint(path)
    crops = build_crop_set(split_labels(load_labels(), split), config)  # type: ignore[arg-type]
    return np.asarray(predict_probabilities(net, to_network_input(crops.images, config)), dtype=np.float32), crops


def confusion_markdown(evaluation: Evaluation) -> str:
    lines = ["| label \\ predicted | " + " | ".join(CLASS_NAMES) + " | recall |", "|---" * 10 + "|"]
    for k, row in enumerate(evaluation.confusion):
        lines.append(f"| **{CLASS_NAMES[k]}** | " + " | ".join(str(int(v)) for v in row) + f" | {evaluation.recall[k]:.2f} |")
    return "\n".join(lines)


def metrics_row(evaluation: Evaluation) -> str:
    m = evaluation.metrics
    return (
        f"| {evaluation.name} | {100 * m['top1']:.1f} % | {100 * m['within_one_class']:.1f} % | "
        f"{m['mae_class_deg']:.1f}° | {m['mae_continuous_deg']:.1f}° |"
    )


METRICS_HEADER = "| model | top-1 | within one class | MAE class centre | MAE continuous |\n| --- | --- | --- | --- | --- |"


def save_confusion_png(evaluation: Evaluation, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.imshow(evaluation.confusion / np.maximum(evaluation.confusion.sum(axis=1, keepdims=True), 1), cmap="Blues", vmin=0, vmax=1)
    for (i, j), value in np.ndenumerate(evaluation.confusion):
        ax.text(j, i, str(int(value)), ha="center", va="center", fontsize=8)
    ax.set_xticks(range(8), CLASS_NAMES)
    ax.set_yticks(range(8), CLASS_NAMES)
    ax.set(xlabel="predicted", ylabel="label", title=f"{evaluation.name}: top-1 {100 * evaluation.metrics['top1']:.1f} %")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_report(evaluation: Evaluation, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    recall = {CLASS_NAMES[k]: round(float(r), 4) for k, r in enumerate(evaluation.recall)}
    (out / "metrics.json").write_text(
        json.dumps(
            {"name": evaluation.name, **evaluation.metrics, "per_class_recall": recall, "confusion": evaluation.confusion.tolist()},
            indent=1,
        )
    )
    (out / "report.md").write_text(
        f"# {evaluation.name} on the PETS09-S2L1 val persons\n\n{METRICS_HEADER}\n{metrics_row(evaluation)}\n\n"
        f"Confusion matrix (rows labels, columns predictions):\n\n{confusion_markdown(evaluation)}\n"
    )
    save_confusion_png(evaluation, out / "confusion.png")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="facing eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("models", type=Path, nargs="+", help=".onnx files or training checkpoints (.pt)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--split", choices=["val", "train"], default="val")
    parser.add_argument("--name", action="append", default=[], help="a model's name in the report (once per model, in order)")
    parser.add_argument("--baselines", type=Path, help="baselines.json of `facing baselines`, added to the comparison")
    args = parser.parse_args(argv)
    if args.name and len(args.name) != len(args.models):
        parser.error(f"give --name once per model ({len(args.models)}), or not at all")
    names = args.name or [m.parent.name if m.suffix == ".pt" else m.stem for m in args.models]
    rows = []
    for path, name in zip(args.models, names):
        probabilities, crops = model_probabilities(path, args.split)
        evaluation = evaluate_probabilities(name, probabilities, crops)
        write_report(evaluation, args.out / name if len(args.models) > 1 else args.out)
        rows.append(metrics_row(evaluation))
    if args.baselines:
        for name, metrics in json.loads(args.baselines.read_text()).items():
            rows.append(metrics_row(Evaluation(name, metrics, np.zeros((8, 8), dtype=np.int64))))
    table = f"{METRICS_HEADER}\n" + "\n".join(rows) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "comparison.md").write_text(table)
    print(table)


if __name__ == "__main__":
    main()
