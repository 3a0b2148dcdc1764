"""A tiny end-to-end run: train on real PETS crops, export, serve the result."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from facing.core.classifier import OrientationClassifier
from facing.model.export import export
from facing.model.train import parse_args, train

pytestmark = pytest.mark.slow


def test_a_tiny_training_run_exports_a_servable_model(
    tmp_path: Path, pets_dir: Path, video_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("FACING_CACHE_DIR", str(tmp_path / "cache"))
    cfg = parse_args(["--out", str(tmp_path / "run"), "--steps", "30", "--eval-every", "10", "--jitter-copies", "1"])
    summary = train(cfg)
    for name in ("checkpoint.pt", "history.json", "metrics.json", "learning_curve.png"):
        assert (tmp_path / "run" / name).is_file(), name
    history = json.loads((tmp_path / "run" / "history.json").read_text())
    assert [h["step"] for h in history] == [10, 20, 30]
    assert history[-1]["train_loss"] < history[0]["train_loss"] + 0.5  # it trains, it does not diverge
    assert summary["data"]["train_boxes"] == 2064 and summary["data"]["val_boxes"] == 681

    result = export(tmp_path / "run" / "checkpoint.pt", tmp_path / "bundle")
    card = (tmp_path / "bundle" / "MODEL_CARD.md").read_text()
    assert f"{100 * result['val']['top1']:.1f} %" in card
    classifier = OrientationClassifier.load(Path(result["path"]))
    probabilities = classifier.classify(np.zeros((2, 32, 32, 3), dtype=np.uint8))
    assert probabilities.shape == (2, 8)


def test_training_is_deterministic_for_a_seed(tmp_path: Path, pets_dir: Path, video_path: Path) -> None:
    runs = []
    for name in ("a", "b"):
        summary = train(parse_args(["--out", str(tmp_path / name), "--steps", "10", "--eval-every", "10", "--jitter-copies", "1"]))
        runs.append(summary["val"])
    assert runs[0] == runs[1]


def test_a_config_file_sets_values_and_flags_win(tmp_path: Path) -> None:
    config = tmp_path / "train.toml"
    config.write_text('steps = 42\nlr = 0.005\nout = "runs/x"\n')
    cfg = parse_args(["--config", str(config), "--lr", "0.002"])
    assert cfg.steps == 42 and cfg.lr == 0.002 and cfg.out == Path("runs/x")
    config.write_text("stepz = 1\n")
    with pytest.raises(SystemExit, match="train.toml: --stepz: Extra inputs are not permitted"):
        parse_args(["--config", str(config)])


def test_a_stopped_run_resumes_where_it_stopped(tmp_path: Path, pets_dir: Path, video_path: Path) -> None:
    whole = train(parse_args(["--out", str(tmp_path / "whole"), "--steps", "20", "--eval-every", "10", "--jitter-copies", "1"]))
    train(parse_args(["--out", str(tmp_path / "split"), "--steps", "10", "--eval-every", "10", "--jitter-copies", "1"]))
    resumed = train(
        parse_args(["--out", str(tmp_path / "split"), "--steps", "20", "--eval-every", "10", "--jitter-copies", "1", "--resume"])
    )
    history = json.loads((tmp_path / "split" / "history.json").read_text())
    assert [h["step"] for h in history] == [10, 20]
    assert resumed["val"] == whole["val"]


def test_pretraining_on_synthetic_people_then_fine_tuning_on_real(tmp_path: Path, pets_dir: Path, video_path: Path) -> None:
    from facing.core.config import ModelConfig
    from facing.model.synth.generate import generate, save

    config = ModelConfig()
    crops, poses = generate(32, seed=1, config=config, workers=1, style="first")
    save(crops, poses, tmp_path / "synth", config, seed=1, seconds=0.0, style="first")
    assert (tmp_path / "synth" / "manifest.csv").read_text().count("\n") == 33
    assert json.loads((tmp_path / "synth" / "config.json").read_text())["style"] == "first"
    synthetic = train(parse_args(["--out", str(tmp_path / "s"), "--synth", str(tmp_path / "synth"), "--steps", "10", "--eval-every", "10"]))
    assert synthetic["data"]["train_crops"] == 32
    tuned = train(
        parse_args(
            [
                "--out",
                str(tmp_path / "t"),
                "--init",
                str(tmp_path / "s" / "checkpoint.pt"),
                "--steps",
                "10",
                "--eval-every",
                "10",
                "--jitter-copies",
                "1",
            ]
        )
    )
    assert tuned["data"]["pretrained_on"].startswith("synthetic people")
    card = export(tmp_path / "t" / "checkpoint.pt", tmp_path / "bundle", comparison="| a | b |\n| --- | --- |\n")
    text = (tmp_path / "bundle" / "MODEL_CARD.md").read_text()
    assert "Pre-training" in text and "Compared on the same val persons" in text and card["val"]["count"] == 681

    mixed = train(
        parse_args(
            [
                "--out",
                str(tmp_path / "m"),
                "--synth",
                str(tmp_path / "synth"),
                "--mix-real",
                "0.5",
                "--init",
                str(tmp_path / "s" / "checkpoint.pt"),
            ]
            + ["--steps", "10", "--eval-every", "10", "--jitter-copies", "1"]
        )
    )
    assert mixed["data"]["synthetic_crops"] == 32 and mixed["data"]["train_crops"] == 2 * mixed["data"]["train_boxes"]
    export(tmp_path / "m" / "checkpoint.pt", tmp_path / "mixed")
    text = (tmp_path / "mixed" / "MODEL_CARD.md").read_text()
    assert "Mixed training**: 32 crops of synthetic people" in text and f"({mixed['data']['train_boxes']} boxes" in text


def test_circular_targets_peak_at_the_true_class_and_wrap_round_the_circle() -> None:
    import torch

    from facing.model.train import circular_targets

    centres = torch.arange(8, dtype=torch.float32) * 45.0
    targets = circular_targets(torch.tensor([0.0, 350.0, 40.0, 180.0]), centres, sigma_deg=20.0)
    assert torch.allclose(targets.sum(dim=1), torch.ones(4))
    assert targets.argmax(dim=1).tolist() == [0, 0, 1, 4]
    # 350° lies between 315° and 0°, nearer 0°: the mass wraps to class 7, not to class 1.
    assert targets[1, 7] > targets[1, 1]
    assert torch.isclose(targets[0, 1], targets[0, 7])  # symmetric about the true angle
    assert targets[3, 4] > 0.5 and targets[3, 0] < 1e-6


def test_mirroring_maps_the_continuous_angle_with_the_class() -> None:
    import torch

    from facing.core.orientation import angle_to_class, mirror_angle
    from facing.model.train import augment

    theta = torch.tensor([10.0, 100.0, 200.0, 300.0] * 16)
    labels = torch.from_numpy(angle_to_class(theta.numpy()))
    _, mirrored_labels, mirrored_theta = augment(torch.zeros(64, 3, 4, 4), labels, theta, torch.Generator().manual_seed(0))
    assert angle_to_class(mirrored_theta.numpy()).tolist() == mirrored_labels.tolist()
    flipped = mirrored_theta != theta
    assert flipped.any() and (~flipped).any()
    assert np.allclose(mirrored_theta[flipped].numpy(), mirror_angle(theta[flipped].numpy()))


def test_mirroring_flips_real_crops_with_their_labels() -> None:
    """Real side views (classes 2 and 6, which a flip swaps) of the eye-level training set: each crop
    whose label was mirrored is its original flipped left–right, brightness aside, and each other
    crop is its original. Flipping the labels and not the images fails here (zeros cannot tell)."""
    import torch

    from facing.bench.eyelevel import load_images, load_persons, training_dir
    from facing.core.config import ModelConfig
    from facing.core.crop import cut_crops, to_network_input
    from facing.model.train import augment

    persons = load_persons(training_dir())
    side = np.flatnonzero(np.isin(persons.label, (2, 6)))[:32]
    images = load_images(training_dir(), [persons.image[i] for i in side])
    config = ModelConfig()
    crops = np.concatenate([cut_crops(images[persons.image[i]], persons.box[i : i + 1], config) for i in side])
    originals = torch.from_numpy(to_network_input(crops, config))
    labels = torch.from_numpy(persons.label[side])
    out, out_labels, _ = augment(originals, labels, torch.from_numpy(persons.theta_deg[side]).float(), torch.Generator().manual_seed(1))

    def correlation(a: torch.Tensor, b: torch.Tensor) -> float:
        return float(np.corrcoef(a.flatten().numpy(), b.flatten().numpy())[0, 1])

    flipped = out_labels != labels
    assert flipped.any() and (~flipped).any()
    assert (out_labels[flipped] == (8 - labels[flipped]) % 8).all()
    for i in range(len(side)):
        as_flipped, as_is = correlation(out[i], originals[i].flip(2)), correlation(out[i], originals[i])
        if flipped[i]:
            assert as_flipped > 0.999 and as_is < as_flipped
        else:
            assert as_is > 0.999 and as_flipped < as_is


def test_a_larger_input_trains_exports_and_serves_at_its_size(tmp_path: Path, pets_dir: Path, video_path: Path) -> None:
    args = ["--out", str(tmp_path / "run"), "--steps", "10", "--eval-every", "10", "--jitter-copies", "1", "--input-size", "48"]
    summary = train(parse_args(args))
    assert summary["model_config"]["input_size"] == 48
    classifier = OrientationClassifier.load(Path(export(tmp_path / "run" / "checkpoint.pt", tmp_path / "bundle")["path"]))
    assert classifier.config.input_size == 48
    assert classifier.classify(np.zeros((3, 48, 48, 3), dtype=np.uint8)).shape == (3, 8)


def test_an_input_size_the_net_cannot_halve_twice_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="--input-size: Input should be a multiple of 4"):
        train(parse_args(["--out", str(tmp_path / "run"), "--input-size", "30"]))


def test_erasing_blanks_one_rectangle_of_the_stated_size() -> None:
    import torch

    from facing.model.train import erase_rectangles

    images = torch.randn(100, 3, 32, 32, generator=torch.Generator().manual_seed(1)) + 10.0  # no pixel is 0 before
    erased = erase_rectangles(images, torch.Generator().manual_seed(0), probability=1.0)
    for before, after in zip(images, erased, strict=True):
        blank = (after == 0).all(dim=0)
        rows, cols = blank.any(dim=1).nonzero().flatten(), blank.any(dim=0).nonzero().flatten()
        height, width = int(rows.max() - rows.min() + 1), int(cols.max() - cols.min() + 1)
        assert 8 <= height <= 16 and 8 <= width <= 16
        assert int(blank.sum()) == height * width  # one solid rectangle
        assert torch.equal(after[:, ~blank], before[:, ~blank])
    assert torch.equal(erase_rectangles(images, torch.Generator().manual_seed(0), probability=0.0), images)


def test_a_regularised_run_keeps_averaged_weights_resumes_and_exports_as_the_paper_net(
    tmp_path: Path, pets_dir: Path, video_path: Path
) -> None:
    import torch

    common = ["--steps", "20", "--eval-every", "10", "--jitter-copies", "1", "--erase", "0.5", "--dropout", "0.3"]
    raw = train(parse_args(["--out", str(tmp_path / "raw"), *common]))
    whole = train(parse_args(["--out", str(tmp_path / "whole"), *common, "--ema", "0.9"]))
    assert whole["val"] != raw["val"]  # what is evaluated is the average, not the raw weights
    train(parse_args(["--out", str(tmp_path / "split"), *common, "--ema", "0.9", "--steps", "10"]))
    resumed = train(parse_args(["--out", str(tmp_path / "split"), *common, "--ema", "0.9", "--resume"]))
    assert resumed["val"] == whole["val"]
    kept = torch.load(tmp_path / "whole" / "checkpoint.pt", weights_only=False)["state_dict"]
    assert not any(key.startswith("module.") or key == "n_averaged" for key in kept)  # loads into a plain net
    classifier = OrientationClassifier.load(Path(export(tmp_path / "whole" / "checkpoint.pt", tmp_path / "bundle")["path"]))
    assert classifier.classify(np.zeros((2, 32, 32, 3), dtype=np.uint8)).shape == (2, 8)
    card = (tmp_path / "bundle" / "MODEL_CARD.md").read_text()
    for clause in ("rectangle blanked in 50 % of the crops", "dropout 0.3", "moving average of the weights (decay 0.9)"):
        assert clause in card
    with pytest.raises(SystemExit, match="--ema"):
        train(parse_args(["--out", str(tmp_path / "bad"), "--ema", "1.5"]))


def test_a_run_trains_on_the_users_own_class_folders(tmp_path: Path, pets_dir: Path, video_path: Path) -> None:
    """``--data``: people crops a user brings, in class folders (model.loaders), here cut from real
    PETS train frames; the PETS val persons still choose the checkpoint."""
    import cv2

    from facing.model.pets import load_labels, read_frames, split_labels

    labels = split_labels(load_labels(pets_dir), "train")
    pick = np.flatnonzero(np.isin(labels.frame, np.unique(labels.frame)[:12]))
    frames = read_frames(video_path, {int(f) for f in labels.frame[pick]})
    for n, i in enumerate(pick):
        x, y, w, h = (int(round(v)) for v in labels.box[i])
        person = frames[int(labels.frame[i])][max(0, y) : y + h, max(0, x) : x + w]
        folder = tmp_path / "mine" / str(int(labels.label[i]))
        folder.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(folder / f"{n}.png"), cv2.cvtColor(person, cv2.COLOR_RGB2BGR))
    cfg = parse_args(["--out", str(tmp_path / "run"), "--data", str(tmp_path / "mine"), "--steps", "4", "--eval-every", "2"])
    summary = train(cfg)
    assert summary["data"]["dataset"] == "user crops (mine)" and summary["data"]["train_crops"] == len(pick)
    assert (tmp_path / "run" / "checkpoint.pt").is_file()


def test_data_and_synth_are_refused_together_and_a_missing_path_before_any_work(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="not both"):
        train(parse_args(["--out", str(tmp_path / "a"), "--data", str(tmp_path), "--synth", str(tmp_path)]))
    with pytest.raises(SystemExit, match="does not exist"):
        train(parse_args(["--out", str(tmp_path / "b"), "--data", str(tmp_path / "nowhere")]))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.parametrize(
    ("flags", "said"),
    [
        (["--steps", "0"], "--steps: Input should be greater than or equal to 1"),
        (["--batch-size", "0"], "--batch-size: Input should be greater than or equal to 1"),
        (["--lr", "0"], "--lr: Input should be greater than 0"),
        (["--label-sigma", "-1"], "--label-sigma"),
        (["--mix-real", "1"], "--mix-real: Input should be less than 1"),
        (["--dropout", "-0.1"], "--dropout: Input should be greater than or equal to 0"),
        (["--erase", "2"], "--erase: Input should be less than 1"),
        (["--crop-mode", "zoom"], "--crop-mode: Input should be 'square' or 'stretch'"),
        (["--input-size", "30"], "--input-size: Input should be a multiple of 4"),
        (["--steps", "many"], "--steps: Input should be a valid integer"),
        (["--init", "nowhere.pt"], "--init: nowhere.pt does not exist"),
        (["--synth", "nowhere"], "--synth: nowhere does not exist"),
    ],
)
def test_every_bad_setting_is_refused_before_any_data_is_built(tmp_path: Path, flags: list[str], said: str) -> None:
    with pytest.raises(SystemExit, match=re.escape(said)):
        train(parse_args(["--out", str(tmp_path / "run"), *flags]))
    assert not (tmp_path / "run").exists()


def test_all_of_a_runs_problems_are_said_at_once(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as refused:
        train(parse_args(["--out", str(tmp_path / "run"), "--steps", "0", "--ema", "1"]))
    assert "--steps" in str(refused.value) and "--ema" in str(refused.value)


def real_crops(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first ``count`` people of the eye-level training set, cropped to 32 × 32: side and back
    views, whose mirror images differ from them (a zero tensor is its own mirror)."""
    import cv2

    from facing.bench.eyelevel import load_images, load_persons

    directory = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "eyelevel-train"
    persons = load_persons(directory).subset(range(count))
    images = load_images(directory, persons.image)
    crops = []
    for name, (x, y, w, h) in zip(persons.image, persons.box.astype(int)):
        crop = images[name][max(0, y) : y + h, max(0, x) : x + w]
        crops.append(cv2.resize(crop, (32, 32), interpolation=cv2.INTER_AREA))
    batch = np.stack(crops).transpose(0, 3, 1, 2).astype(np.float32) / 255.0
    return batch, persons.label, persons.theta_deg


def test_augmentation_mirrors_each_real_crop_exactly_when_it_mirrors_its_label() -> None:
    import torch

    from facing.model.train import augment

    crops, labels, theta = real_crops(48)
    images = torch.from_numpy(crops)
    out, out_labels, out_theta = augment(
        images, torch.from_numpy(labels), torch.from_numpy(theta).float(), torch.Generator().manual_seed(3)
    )
    mirrored_label = ~np.isclose(out_theta.numpy(), theta % 360.0)
    own_mirror = np.isclose(theta % 180.0, 0.0)  # θ = 0 or 180 is its own mirror: the label cannot tell
    flat = lambda t: (t - t.mean()).flatten()  # noqa: E731 - brightness and contrast jitter: compare by correlation
    checked = 0
    for i in np.flatnonzero(~own_mirror):
        as_is = float(torch.nn.functional.cosine_similarity(flat(out[i]), flat(images[i]), dim=0))
        as_mirror = float(torch.nn.functional.cosine_similarity(flat(out[i]), flat(images[i].flip(2)), dim=0))
        assert (as_mirror > as_is) == mirrored_label[i], (i, labels[i], as_is, as_mirror)
        assert out_labels[i] == (8 - labels[i]) % 8 if mirrored_label[i] else out_labels[i] == labels[i]
        checked += 1
    assert checked >= 30 and mirrored_label[~own_mirror].any() and not mirrored_label[~own_mirror].all()
