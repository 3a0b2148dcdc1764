"""Train the orientation net; select on PETS09-S2L1's val persons.

Reads top to bottom: settings, data, model, loop, outputs. Training data are the PETS train
persons (default) or a synthetic set (``--synth DIR`` from ``facing synth``); ``--init`` starts
from another run's weights, which is how the paper's two steps go (pre-train on many
synthetic people, fine-tune on real ones). A run writes to ``--out``: ``checkpoint.pt`` (the
best step on val top-1), ``last.pt`` (for ``--resume``), ``history.json``,
``learning_curve.png`` and ``metrics.json``. ``python -m facing.model.export`` turns the checkpoint
into the ONNX model.

    facing train --out runs/real                                   # real people only
    facing train --out runs/synth --synth data/synth               # synthetic only
    facing train --out runs/synth-real --init runs/synth/checkpoint.pt --lr 3e-4
    facing train --out runs/onehot --label-sigma 0                 # the paper's one-hot loss
    facing train --config train.toml                               # settings from a file; flags win
    facing train --out /tmp/t --steps 20                           # a smoke run in seconds
"""

from __future__ import annotations

import argparse
import json
import time
import tomllib
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import torch
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator
from torch import nn
from tqdm import tqdm

from facing.core.config import CropMode, ModelConfig, Normalisation
from facing.core.crop import to_network_input
from facing.core.metrics import orientation_metrics
from facing.model.dataset import CropSet, build_crop_set
from facing.model.net import build_net
from facing.model.pets import load_labels, split_labels


def _exists_where_given(path: str) -> str:
    if path and not Path(path).exists():
        raise ValueError(f"{path} does not exist")
    return path


ExistingOrNone = Annotated[str, AfterValidator(_exists_where_given)]  # "" where not given
Share = Annotated[float, Field(ge=0.0, lt=1.0)]


class TrainConfig(BaseModel):
    """Every setting of a run: defaults here, a TOML file over them, flags over that; checked when
    it is built, all problems at once, before any data is built or file written."""

    model_config = ConfigDict(extra="forbid")

    out: Path = Path("runs/paper")  # where checkpoint, curves and metrics go
    synth: ExistingOrNone = ""  # a `facing synth` directory to train on instead of the PETS train persons
    data: ExistingOrNone = ""  # your own labelled crops instead (model/loaders.py): a folder of class folders or a CSV manifest
    mix_real: Share = 0.0  # with --synth or --data: this fraction of every batch comes from the PETS train persons
    init: ExistingOrNone = ""  # a checkpoint whose weights (and model config) this run starts from
    resume: bool = False  # continue from out/last.pt where a run stopped
    steps: int = Field(1500, ge=1)  # optimiser steps (the paper: 3,000 of 100; real-only overfits long before)
    batch_size: int = Field(100, ge=1)  # the paper's minibatch
    lr: float = Field(1e-3, gt=0.0)  # AdamW learning rate
    weight_decay: float = Field(1e-4, ge=0.0)  # decoupled (AdamW); the net has no dropout, as in the paper
    jitter_copies: int = Field(4, ge=0)  # extra jittered-box crops per PETS train box (detector boxes are loose)
    eval_every: int = Field(50, ge=1)  # steps between val evaluations; the best one is kept
    seed: int = 0  # fixes init, batches, jitter and augmentation
    threads: int = Field(2, ge=1)  # torch intra-op threads (these machines have two cores)
    # The model config's own fields (facing.core.config.ModelConfig), with its defaults: they are
    # stated there once, and the exported model carries them (a checkpoint given by --init brings its own).
    crop_mode: CropMode = ModelConfig.crop_mode
    crop_context: float = Field(ModelConfig.crop_context, ge=0.0)
    input_size: int = Field(ModelConfig.input_size, ge=8, multiple_of=4)  # the net halves it twice
    normalisation: Normalisation = ModelConfig.normalisation
    # Degrees: targets spread over the classes near the true angle (see circular_targets); 0 is
    # the paper's one-hot cross-entropy. Chosen on the val persons from 12, 20, 30 and 45 (docs/training.md).
    label_sigma: float = Field(30.0, ge=0.0)
    # Regularisers beyond the paper, for 13 training persons a net can memorise (docs/training.md):
    # the probability that a random rectangle of a crop is blanked out, and the decay of an
    # exponential moving average of the weights that is evaluated and kept instead of the raw
    # ones (0: off). Shuffling colours was tried too and cost 5 points: skin against hair is
    # much of what tells a face from the back of a head at 32 × 32.
    erase: Share = 0.0
    ema: Share = 0.0
    dropout: Share = 0.0  # share of the fully connected layers' outputs dropped in training (the paper: none)

    @model_validator(mode="after")
    def _one_source_of_crops(self) -> TrainConfig:
        if self.synth and self.data:
            raise ValueError("give --synth or --data, not both")
        return self


def flag(field: str) -> str:
    return "--" + field.replace("_", "-")


def problems_of(error: ValidationError) -> str:
    """A run's settings' problems, each by its flag, in one line."""
    said = []
    for problem in error.errors():
        where = ".".join(str(part) for part in problem["loc"])
        message = str(problem["msg"]).removeprefix("Value error, ")
        said.append(f"{flag(where)}: {message}" if where else message)
    return "; ".join(said)


def parse_args(argv: list[str] | None = None) -> TrainConfig:
    """The run's settings from ``argv`` (and ``--config FILE``); a problem exits with all of them said."""
    parser = argparse.ArgumentParser(prog="facing train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, help="TOML file of the settings below; flags given on the command line win")
    for name, field in TrainConfig.model_fields.items():
        if field.annotation is bool:
            parser.add_argument(flag(name), action=argparse.BooleanOptionalAction, default=None)
        else:
            parser.add_argument(flag(name), default=None, help=f"default: {field.default}")
    args = vars(parser.parse_args(argv))
    values: dict[str, Any] = {}
    config_path = args.pop("config")
    if config_path is not None:
        values.update(tomllib.loads(config_path.read_text()))
    values.update({k: v for k, v in args.items() if v is not None})
    try:
        return TrainConfig.model_validate(values)
    except ValidationError as exc:
        where = f"{config_path}: " if config_path is not None else ""
        raise SystemExit(f"facing train: {where}{problems_of(exc)}") from None


def augment(
    images: torch.Tensor,
    labels: torch.Tensor,
    theta_deg: torch.Tensor,
    generator: torch.Generator,
    erase: float = 0.0,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Mirror half the batch (class k ↔ (8 − k) mod 8, θ ↔ −θ) and jitter brightness and contrast;
    blank a rectangle of an ``erase`` share of the crops."""
    n = images.shape[0]
    flip = torch.rand(n, generator=generator) < 0.5
    images = torch.where(flip[:, None, None, None], images.flip(3), images)
    labels = torch.where(flip, (8 - labels) % 8, labels)
    theta_deg = torch.where(flip, (360.0 - theta_deg) % 360.0, theta_deg)
    if erase > 0:
        images = erase_rectangles(images, generator, erase)
    gain = 1.0 + 0.3 * (torch.rand(n, 1, 1, 1, generator=generator) - 0.5)
    bias = 0.3 * (torch.rand(n, 1, 1, 1, generator=generator) - 0.5)
    return images * gain + bias, labels, theta_deg


def erase_rectangles(images: torch.Tensor, generator: torch.Generator, probability: float) -> torch.Tensor:
    """Blank (set to 0, the mean of a standardised crop) a rectangle a quarter to a half of the
    crop's height and width in a ``probability`` share of the crops: bags, railings and other
    people hide parts of a body, and the net should not hang on any one part."""
    n, _, height, width = images.shape
    chosen = torch.rand(n, generator=generator) < probability
    h = (height * (0.25 + 0.25 * torch.rand(n, generator=generator))).long()
    w = (width * (0.25 + 0.25 * torch.rand(n, generator=generator))).long()
    y0 = (torch.rand(n, generator=generator) * (height - h + 1)).long()
    x0 = (torch.rand(n, generator=generator) * (width - w + 1)).long()
    rows = torch.arange(height)[None, :, None]
    cols = torch.arange(width)[None, None, :]
    inside = (rows >= y0[:, None, None]) & (rows < (y0 + h)[:, None, None]) & (cols >= x0[:, None, None]) & (cols < (x0 + w)[:, None, None])
    mask = (inside & chosen[:, None, None])[:, None, :, :]
    return images.masked_fill(mask, 0.0)


def circular_targets(theta_deg: torch.Tensor, centres_deg: torch.Tensor, sigma_deg: float) -> torch.Tensor:
    """Class probabilities falling off with the angle from θ to each class centre (a wrapped
    Gaussian of width ``sigma_deg``): a body at 40° is mostly class 1 (45°), less class 0 and 2,
    and almost nothing behind, so the loss stops punishing a neighbour as hard as the opposite side."""
    gap = (theta_deg[:, None] - centres_deg[None, :] + 180.0) % 360.0 - 180.0
    return torch.softmax(-0.5 * (gap / sigma_deg) ** 2, dim=1)


@torch.no_grad()
def predict_probabilities(net: nn.Module, inputs: np.ndarray, batch_size: int = 512) -> np.ndarray:
    net.eval()
    out = [torch.softmax(net(torch.from_numpy(inputs[i : i + batch_size])), dim=1).numpy() for i in range(0, len(inputs), batch_size)]
    return np.concatenate(out) if out else np.zeros((0, 8), dtype=np.float32)


def save_learning_curve(history: list[dict[str, float]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [h["step"] for h in history]
    fig, (ax_loss, ax_acc) = plt.subplots(1, 2, figsize=(10, 4))
    ax_loss.plot(steps, [h["train_loss"] for h in history], label="train")
    ax_loss.plot(steps, [h["val_loss"] for h in history], label="val")
    ax_loss.set(xlabel="step (batch of 100)", ylabel="cross-entropy", title="Loss")
    ax_acc.plot(steps, [h["train_top1"] for h in history], label="train (recent batches)")
    ax_acc.plot(steps, [h["val_top1"] for h in history], label="val top-1")
    ax_acc.plot(steps, [h["val_within_one"] for h in history], label="val within one class")
    ax_acc.set(xlabel="step (batch of 100)", ylabel="accuracy", ylim=(0, 1), title=title)
    for ax in (ax_loss, ax_acc):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def model_config_for(cfg: TrainConfig) -> ModelConfig:
    """The model config of a run: the initial checkpoint's, or built from the flags."""
    if cfg.init:
        return ModelConfig.from_json(torch.load(cfg.init, map_location="cpu", weights_only=False)["model_config"])
    return ModelConfig(
        crop_mode=cfg.crop_mode,
        crop_context=cfg.crop_context,
        normalisation=cfg.normalisation,
        input_size=cfg.input_size,
    )


def training_set(cfg: TrainConfig, model_config: ModelConfig) -> tuple[CropSet, dict[str, Any]]:
    if cfg.data:
        from facing.model.loaders import load_user_crops

        try:
            crops = load_user_crops(Path(cfg.data), model_config)
        except (OSError, ValueError) as error:
            raise SystemExit(f"--data: {error}") from error
        return crops, {"dataset": f"user crops ({Path(cfg.data).name})", "train_crops": len(crops)}
    if cfg.synth:
        from facing.model.synth.generate import load_synthetic

        directory = Path(cfg.synth)
        made_with = ModelConfig.from_json(json.dumps(json.loads((directory / "config.json").read_text())["model_config"]))
        if (made_with.crop_mode, made_with.crop_context, made_with.input_size) != (
            model_config.crop_mode,
            model_config.crop_context,
            model_config.input_size,
        ):
            raise SystemExit(f"{directory} was cut with another crop policy than this run's model config")
        crops = load_synthetic(directory)
        return crops, {"dataset": f"synthetic people ({directory.name})", "train_crops": len(crops)}
    crops = build_crop_set(split_labels(load_labels(), "train"), model_config, cfg.jitter_copies, cfg.seed)
    return crops, {
        "dataset": "PETS09-S2L1 view 1, walking-direction labels",
        "train_boxes": len(crops) // (1 + cfg.jitter_copies),
        "train_crops": len(crops),
    }


def train(cfg: TrainConfig) -> dict[str, Any]:
    model_config = model_config_for(cfg)
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    generator = torch.Generator().manual_seed(cfg.seed)
    cfg.out.mkdir(parents=True, exist_ok=True)

    # Data: training crops, and the val persons' crops from their exact boxes.
    train_set, data = training_set(cfg, model_config)
    val_set = build_crop_set(split_labels(load_labels(), "val"), model_config)
    data["val_boxes"] = len(val_set)
    train_x = torch.from_numpy(to_network_input(train_set.images, model_config))
    train_y = torch.from_numpy(train_set.labels)
    train_theta = torch.from_numpy(train_set.theta_deg.astype(np.float32))
    centres = torch.tensor(model_config.class_centres_deg, dtype=torch.float32)
    # Mixing real people into every synthetic batch keeps the net on PETS's domain while the
    # synthetic people stop it from memorising 13 persons.
    n_real = round(cfg.batch_size * cfg.mix_real) if cfg.synth or cfg.data else 0
    if n_real:
        real_set = build_crop_set(split_labels(load_labels(), "train"), model_config, cfg.jitter_copies, cfg.seed)
        real_x = torch.from_numpy(to_network_input(real_set.images, model_config))
        real_y = torch.from_numpy(real_set.labels)
        real_theta = torch.from_numpy(real_set.theta_deg.astype(np.float32))
        data["mixed_with"] = f"PETS09-S2L1 train persons, {n_real} of every {cfg.batch_size} crops"
        data["synthetic_crops" if cfg.synth else "user_crops"] = data.pop("train_crops")
        data["train_boxes"], data["train_crops"] = len(real_set) // (1 + cfg.jitter_copies), len(real_set)
    val_x = to_network_input(val_set.images, model_config)
    val_y = torch.from_numpy(val_set.labels)

    net = build_net(model_config, cfg.dropout)
    if cfg.init:
        initial = torch.load(cfg.init, map_location="cpu", weights_only=False)
        net.load_state_dict(initial["state_dict"])
        data["pretrained_on"] = initial.get("summary", {}).get("data", {}).get("dataset", cfg.init)
    optimiser = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    # What is evaluated and kept: the raw weights, or their moving average, which averages out
    # the last few hundred steps' noise on so little real data.
    averaged = None
    if cfg.ema:
        ema_fn = torch.optim.swa_utils.get_ema_multi_avg_fn(cfg.ema)  # type: ignore[no-untyped-call]
        averaged = torch.optim.swa_utils.AveragedModel(net, multi_avg_fn=ema_fn)
    kept: nn.Module = averaged.module if averaged is not None else net
    loss_fn = nn.CrossEntropyLoss()

    history: list[dict[str, float]] = []
    best: dict[str, Any] = {"val_top1": -1.0}
    first_step = 1
    last_path = cfg.out / "last.pt"
    if cfg.resume and last_path.is_file():
        last = torch.load(last_path, map_location="cpu", weights_only=False)
        net.load_state_dict(last["state_dict"])
        if averaged is not None:
            averaged.load_state_dict(last["averaged"])
        optimiser.load_state_dict(last["optimiser"])
        generator.set_state(last["generator"])
        torch.set_rng_state(last["torch_rng"])  # dropout draws from torch's own generator
        history, best, first_step = last["history"], last["best"], last["step"] + 1

    recent_loss: list[float] = []
    recent_correct: list[float] = []
    started = time.perf_counter()
    progress = tqdm(range(first_step, cfg.steps + 1), desc="training", unit="step", initial=first_step - 1, total=cfg.steps)
    for step in progress:
        net.train()
        index = torch.randint(0, len(train_y), (cfg.batch_size - n_real,), generator=generator)
        x, y, theta = train_x[index], train_y[index], train_theta[index]
        if n_real:
            real_index = torch.randint(0, len(real_y), (n_real,), generator=generator)
            x, y = torch.cat([x, real_x[real_index]]), torch.cat([y, real_y[real_index]])
            theta = torch.cat([theta, real_theta[real_index]])
        x, y, theta = augment(x, y, theta, generator, cfg.erase)
        logits = net(x)
        loss = loss_fn(logits, circular_targets(theta, centres, cfg.label_sigma) if cfg.label_sigma > 0 else y)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        if averaged is not None:
            averaged.update_parameters(net)
        recent_loss.append(loss.item())
        recent_correct.append(float((logits.argmax(1) == y).float().mean()))

        if step % cfg.eval_every == 0 or step == cfg.steps:
            probabilities = predict_probabilities(kept, val_x)
            val_loss = float(nn.functional.nll_loss(torch.log(torch.from_numpy(probabilities).clamp_min(1e-12)), val_y))
            m = orientation_metrics(probabilities, val_set.labels, val_set.theta_deg)
            record = {
                "step": step,
                "train_loss": float(np.mean(recent_loss)),
                "train_top1": float(np.mean(recent_correct)),
                "val_loss": val_loss,
                "val_top1": m.top1,
                "val_within_one": m.within_one_class,
                "val_mae_continuous_deg": m.mae_continuous_deg,
            }
            history.append(record)
            recent_loss.clear()
            recent_correct.clear()
            progress.set_postfix(loss=f"{record['train_loss']:.3f}", val_top1=f"{m.top1:.3f}")
            if m.top1 > best["val_top1"]:
                best = {
                    "val_top1": m.top1,
                    "step": step,
                    "metrics": m.as_dict(),
                    "state": {k: v.clone() for k, v in kept.state_dict().items()},
                }
            torch.save(
                {
                    "state_dict": net.state_dict(),
                    "averaged": averaged.state_dict() if averaged is not None else None,
                    "optimiser": optimiser.state_dict(),
                    "generator": generator.get_state(),
                    "torch_rng": torch.get_rng_state(),
                    "history": history,
                    "best": best,
                    "step": step,
                },
                last_path,
            )

    summary = {
        "train": cfg.model_dump(mode="json"),
        "model_config": json.loads(model_config.to_json()),
        "data": data,
        "best_step": best["step"],
        "val": best["metrics"],
        "seconds": round(time.perf_counter() - started, 1),
    }
    torch.save({"state_dict": best["state"], "model_config": model_config.to_json(), "summary": summary}, cfg.out / "checkpoint.pt")
    (cfg.out / "history.json").write_text(json.dumps(history, indent=1))
    (cfg.out / "metrics.json").write_text(json.dumps(summary, indent=1))
    save_learning_curve(history, cfg.out / "learning_curve.png", f"Accuracy on PETS val persons ({data['dataset']})")
    return summary


def main(argv: list[str] | None = None) -> None:
    summary = train(parse_args(argv))
    print(json.dumps({"best_step": summary["best_step"], "val": summary["val"]}, indent=1))


if __name__ == "__main__":
    main()
