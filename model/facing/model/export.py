"""Export a training checkpoint to the ONNX model the service loads, and write its card.

    python -m facing.model.export runs/paper/checkpoint.pt --out service/facing/service/models

The ONNX graph takes ``input`` (N × 3 × S × S float32, normalised as the model config says)
and returns ``probabilities`` (N × 8, softmax included), with a dynamic batch axis. Its
metadata carries the model config (``facing.config``), the val metrics (``facing.metrics``)
and a description of the data (``facing.data``). The card's numbers are measured on the
exported file itself with ONNX Runtime, not copied from training.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import onnx
import torch

from facing.core.config import METADATA_KEY, ModelConfig
from facing.core.metrics import class_distance
from facing.model.evaluate import Evaluation, confusion_markdown, evaluate_probabilities, model_probabilities
from facing.model.net import WithSoftmax, count_parameters, load_checkpoint
from facing.model.pets import VAL_PERSONS

OPSET = 17
INPUT_NAME = "input"
OUTPUT_NAME = "probabilities"


def _export_graph(wrapped: torch.nn.Module, dummy: torch.Tensor, path: Path) -> None:
    torch.onnx.export(
        wrapped,
        (dummy,),
        str(path),
        input_names=[INPUT_NAME],
        output_names=[OUTPUT_NAME],
        dynamic_axes={INPUT_NAME: {0: "batch"}, OUTPUT_NAME: {0: "batch"}},
        opset_version=OPSET,
        dynamo=False,
    )


def export_onnx(net: torch.nn.Module, config: ModelConfig, path: Path, metadata: dict[str, str]) -> None:
    """Write ``net`` (logits) as an ONNX graph of probabilities with the given metadata."""
    wrapped = WithSoftmax(net, mirror=config.test_time_mirror).eval()
    dummy = torch.zeros(1, 3, config.input_size, config.input_size)
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        # The TorchScript exporter is deprecated in favour of dynamo (which needs onnxscript) and
        # warns about the traced LRN's shape arithmetic; the parity test is what guards the graph.
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", UserWarning)
        warnings.filterwarnings("ignore", message="Converting a tensor to a Python boolean")  # torch's TracerWarning
        _export_graph(wrapped, dummy, path)
    write_metadata(path, {METADATA_KEY: config.to_json(), **metadata})


def write_metadata(path: Path, entries: dict[str, str]) -> None:
    """Replace the exported graph's metadata with ``entries``, name Facing its producer, and check it."""
    model = onnx.load(str(path))
    del model.metadata_props[:]
    for key, value in entries.items():
        prop = model.metadata_props.add()
        prop.key, prop.value = key, value
    model.producer_name = "facing"
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def render_card(
    config: ModelConfig, summary: dict[str, Any], evaluation: Evaluation, file_name: str, parameters: int, comparison: str
) -> str:
    val = evaluation.metrics
    matrix = evaluation.confusion
    errors = matrix.sum() - np.trace(matrix)
    distance = class_distance(*np.indices((8, 8)))
    neighbour = matrix[distance == 1].sum() / max(errors, 1)
    far = matrix[distance >= 3].sum() / max(errors, 1)
    train = summary.get("train", {})
    data = summary.get("data", {})
    pretraining = (
        f"- **Pre-training**: {data['pretrained_on']}, then fine-tuned on the real train persons.\n" if data.get("pretrained_on") else ""
    )
    if data.get("mixed_with"):
        pretraining = (
            f"- **Mixed training**: {data.get('synthetic_crops', '?')} crops of {data['dataset']} and, in every batch, the"
            f" {data['mixed_with']}"
            + (f", starting from weights pre-trained on {data['pretrained_on']}" if data.get("pretrained_on") else "")
            + ".\n"
        )
    compared = f"\n## Compared on the same val persons\n\n{comparison.strip()}\n" if comparison else ""
    return f"""# Model card: `{file_name}`

The paper's network (Choi, Lee, Zhang): input 3×{config.input_size}×{config.input_size}, two 5×5×64
stride-2 convolutions with ReLU and local response normalisation, FC 384, FC 192, softmax over
8 classes of 45° (θ as in `docs/orientation.md`). {parameters:,} parameters.

## Data and split
- **Data**: PETS09-S2L1 view 1 (`vtest.avi` from Debian's `opencv-doc`, MOTChallenge ground truth).
  Labels come from walking direction (the person faces where they walk): velocity over ±3 track
  samples, speed over 0.5 m/s; boxes of standing people are not used.
- **Split by person**: train persons 2 4 5 6 7 8 10 12 14 15 16 17 18 ({data.get("train_boxes", "?")} boxes,
  {data.get("train_crops", "?")} crops with jittered boxes); val persons {" ".join(map(str, VAL_PERSONS))}
  ({data.get("val_boxes", "?")} boxes). Persons 1, 9 and 13 are reserved and never used.
- **Crops**: `{config.crop_mode}` of the box scaled by {config.crop_context}, resized to {config.input_size}×{config.input_size} RGB,
  normalised `{config.normalisation}` ({"each crop to zero mean and unit variance" if config.normalisation == "per_image" else f"mean {list(config.mean)}, std {list(config.std)} after scaling to [0, 1]"}).
{"- **Test-time mirroring**: the graph averages each crop's probabilities with its mirror image's (class k ↔ (8 − k) mod 8)." + chr(10) if config.test_time_mirror else ""}{pretraining}- **Training**: {train.get("steps", "?")} steps of batch {train.get("batch_size", "?")}, AdamW lr {train.get("lr", "?")},
  weight decay {train.get("weight_decay", "?")}, {loss_text(float(train.get("label_sigma", 0.0)))}, mirror augmentation (class k ↔ (8 − k) mod 8), brightness and
  contrast jitter{regularisers_text(train)}, seed {train.get("seed", "?")}; the checkpoint kept is the step with the best val top-1
  (step {summary.get("best_step", "?")}), so val is a selection set, not an independent test.

## Val metrics (measured on this ONNX file with ONNX Runtime, {val["count"]} crops)
| measure | value |
| --- | --- |
| top-1 | {100 * val["top1"]:.1f} % |
| within one class (≤ 45°) | {100 * val["within_one_class"]:.1f} % |
| mean absolute error, class centre | {val["mae_class_deg"]:.1f}° |
| mean absolute error, continuous angle (circular mean of probabilities) | {val["mae_continuous_deg"]:.1f}° |

Confusion matrix on the val persons (rows labels, columns predictions, as the paper's Table II):

{confusion_markdown(evaluation)}
{compared}

Learning curves of the run (the paper's Figure 4): `learning_curve.png` beside this card.

## Limits
13 training persons from one elevated outdoor camera: expect much lower accuracy on people seen
at eye level, indoors, sitting or standing still. Of the val errors, {100 * neighbour:.0f} % are to a
neighbouring class and {100 * far:.0f} % are three or four classes off (front and back confused: at
32×32 a face is a few pixels). The walking-direction labels themselves carry a few degrees of noise.

Made by the commands of docs/training.md, "The commands".
"""


def loss_text(label_sigma: float) -> str:
    if label_sigma <= 0:
        return "one-hot cross-entropy (the paper's)"
    return f"cross-entropy against soft targets spread round the circle from the continuous angle (σ = {label_sigma:g}°)"


def regularisers_text(train: dict[str, Any]) -> str:
    """The training run's regularisers beyond the paper, as a clause of the card's training line."""
    parts = []
    if float(train.get("erase", 0.0)) > 0:
        parts.append(f"a random rectangle blanked in {100 * float(train['erase']):g} % of the crops")
    if float(train.get("dropout", 0.0)) > 0:
        parts.append(f"dropout {float(train['dropout']):g} after the fully connected layers")
    if float(train.get("ema", 0.0)) > 0:
        parts.append(f"a moving average of the weights (decay {float(train['ema']):g}) evaluated and kept")
    return "".join(f", {part}" for part in parts)


def export(
    checkpoint: Path, out_dir: Path, name: str = "orientation.onnx", comparison: str = "", test_time_mirror: bool = False
) -> dict[str, Any]:
    net, config, summary = load_checkpoint(checkpoint)
    config = dataclasses.replace(config, test_time_mirror=test_time_mirror)
    onnx_path = out_dir / name

    # Metrics are measured on the exported graph, so first export without them, then again with.
    export_onnx(net, config, onnx_path, {})
    probabilities, val_set = model_probabilities(onnx_path)
    evaluation = evaluate_probabilities(name.removesuffix(".onnx"), probabilities, val_set)
    val = evaluation.metrics
    matrix = evaluation.confusion
    data = {
        "dataset": "PETS09-S2L1 view 1, walking-direction labels",
        "train_persons": [2, 4, 5, 6, 7, 8, 10, 12, 14, 15, 16, 17, 18],
        "val_persons": list(VAL_PERSONS),
        **summary.get("data", {}),
    }
    export_onnx(
        net,
        config,
        onnx_path,
        {
            "facing.metrics": json.dumps({"val": val, "val_confusion": matrix.tolist()}),
            "facing.data": json.dumps(data),
            "facing.version": time.strftime("%Y-%m-%d") + f"-{config.architecture}",
        },
    )
    curve = checkpoint.parent / "learning_curve.png"
    if curve.is_file():
        shutil.copyfile(curve, out_dir / "learning_curve.png")
    (out_dir / "MODEL_CARD.md").write_text(render_card(config, summary, evaluation, name, count_parameters(net), comparison))
    return {"path": str(onnx_path), "val": val}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--out", type=Path, default=Path("service/facing/service/models"))
    parser.add_argument("--name", default="orientation.onnx")
    parser.add_argument("--comparison", type=Path, help="a comparison.md of `facing eval` to put in the card")
    parser.add_argument(
        "--test-time-mirror", action="store_true", help="average each crop's answer with its mirror image's, inside the graph"
    )
    args = parser.parse_args(argv)
    comparison = args.comparison.read_text() if args.comparison else ""
    print(json.dumps(export(args.checkpoint, args.out, args.name, comparison, args.test_time_mirror), indent=1))


if __name__ == "__main__":
    main()
