"""Making a synthetic data set: sample, pose, dress, render, composite, degrade, cut.

    facing synth --n 20000 --out data/synth --seed 0                       # people as they stand
    facing synth --n 20000 --out data/synth-first --seed 0 --style first       # the bundled model's set

Each sample is independent and seeded by (seed, index), so a data set is the same whatever
the number of worker processes. The crop is cut from the rendered frame exactly as the
service cuts it from a detector box (``facing.core.crop.cut_crop`` with the model config), from the
person's tight box jittered as detector boxes are (``model.dataset.jitter_boxes``).
Output: ``crops.npz`` (images, labels, theta_deg), ``manifest.csv`` with one PNG per crop
under ``images/``, ``config.json``, and a contact sheet per class under ``sheets/``.
"""

from __future__ import annotations

import argparse
import csv
import json
import multiprocessing
import os
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from facing.core.config import ModelConfig
from facing.core.crop import cut_crop
from facing.core.orientation import angle_to_class
from facing.model.dataset import CropSet, jitter_boxes
from facing.model.pets import VIDEO_PATH
from facing.model.synth.render import Prop
from facing.model.synth.style import DEFAULT_STYLE, STYLES, PeopleStyle

BACKGROUND_DIR = VIDEO_PATH.parent  # opencv-doc's sample data, beside vtest.avi
# Real photographs that Debian's opencv-doc ships (rooms, desks, buildings, streets, objects);
# never PETS frames and never pictures with people in them.
BACKGROUND_FILES = (
    "home.jpg",
    "box_in_scene.png",
    "stuff.jpg",
    "rubberwhale1.png",
    "left01.jpg",
    "right05.jpg",
    "board.jpg",
    "building.jpg",
    "aero1.jpg",
    "aero3.jpg",
    "graf1.png",
    "leuvenA.jpg",
    "fruits.jpg",
    "orange.jpg",
    "apple.jpg",
)
FRAME_WIDTH, FRAME_HEIGHT = 128, 192
CHUNK = 16  # bodies posed per anny call


@dataclass(frozen=True)
class Sample:
    crop: NDArray[np.uint8]
    theta_deg: float
    pose: str


@dataclass
class RenderedPerson:
    """One rendered person before cropping: the frame, their tight box, θ, the pose's name, and
    the generator that drew them (cropping goes on drawing from it)."""

    frame: NDArray[np.uint8]
    box: NDArray[np.float64]  # [x, y, w, h] of the person's pixels
    theta_deg: float
    pose: str
    rng: np.random.Generator


def load_backgrounds() -> list[NDArray[np.uint8]]:
    images = []
    for name in BACKGROUND_FILES:
        bgr = cv2.imread(str(BACKGROUND_DIR / name), cv2.IMREAD_COLOR)
        if bgr is not None:
            images.append(np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8))
    if not images:
        raise FileNotFoundError(f"no background photographs in {BACKGROUND_DIR}: apt-get install -y opencv-doc")
    return images


def background_patch(backgrounds: list[NDArray[np.uint8]], rng: np.random.Generator) -> NDArray[np.uint8]:
    image = backgrounds[rng.integers(len(backgrounds))]
    h, w = image.shape[:2]
    scale = rng.uniform(0.3, 1.0)
    ph = int(min(h, w * FRAME_HEIGHT / FRAME_WIDTH) * scale)
    pw = int(ph * FRAME_WIDTH / FRAME_HEIGHT)
    y0, x0 = rng.integers(0, h - ph + 1), rng.integers(0, w - pw + 1)
    patch = cv2.resize(image[y0 : y0 + ph, x0 : x0 + pw], (FRAME_WIDTH, FRAME_HEIGHT), interpolation=cv2.INTER_AREA)
    if rng.random() < 0.5:
        patch = patch[:, ::-1]
    gain = rng.uniform(0.6, 1.3)
    return np.asarray(np.clip(patch.astype(np.float32) * gain, 0, 255), dtype=np.uint8)


def degrade(frame: NDArray[np.uint8], rng: np.random.Generator) -> NDArray[np.uint8]:
    """Blur, sensor noise and JPEG artefacts, as a robot's camera adds them."""
    out: NDArray[np.uint8] = frame
    sigma = rng.uniform(0.0, 1.2)
    if sigma > 0.3:
        out = np.asarray(cv2.GaussianBlur(out, (0, 0), sigma), dtype=np.uint8)
    noise = rng.normal(0, rng.uniform(0, 6), out.shape)
    out = np.clip(out.astype(np.float32) + noise, 0, 255).astype(np.uint8)
    quality = int(rng.integers(35, 96))
    ok, encoded = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return np.asarray(cv2.imdecode(encoded, cv2.IMREAD_UNCHANGED), dtype=np.uint8) if ok else out


def prop_colour(rng: np.random.Generator, scale: float = 1.0) -> tuple[float, float, float]:
    from facing.model.synth.appearance import clothing_colour

    r, g, b = (float(c) * scale for c in clothing_colour(rng))
    return r, g, b


def sample_props(
    rng: np.random.Generator, pose: str, heads: NDArray[np.float32], bone: dict[str, int], eye: NDArray[np.float64]
) -> list[Prop]:
    """Chairs under sitting people, bags in some hands, and now and then a desk between the
    camera and the person that hides the legs."""
    props: list[Prop] = []
    if pose == "sitting":
        seat = float(heads[bone["pelvis.L"], 2]) - 0.1
        colour = prop_colour(rng, 0.8)
        props.append(Prop((0.0, 0.05, seat / 2), (0.5, 0.5, seat), colour))
        props.append(Prop((0.0, 0.3, seat + 0.3), (0.5, 0.06, 0.6), colour))
    elif pose in ("standing", "walking") and rng.random() < 0.3:
        x, y, z = (float(v) for v in heads[bone["wrist.L" if rng.random() < 0.5 else "wrist.R"]])
        width, depth, height = rng.uniform(0.25, 0.4), rng.uniform(0.1, 0.16), rng.uniform(0.25, 0.4)
        props.append(Prop((x, y, z - height / 2 - 0.05), (width, depth, height), prop_colour(rng)))
    if rng.random() < 0.1:
        towards = eye[:2] / np.linalg.norm(eye[:2])
        cx, cy = (float(v) for v in towards * rng.uniform(0.5, 0.9))
        yaw = float(np.rad2deg(np.arctan2(towards[1], towards[0]))) + 90
        props.append(Prop((cx, cy, 0.37), (1.2, 0.6, 0.75), prop_colour(rng), yaw))
    return props


def sample_phenotypes(rng: np.random.Generator, labels: list[str]) -> NDArray[np.float64]:
    ranges = {
        "gender": (0, 1),
        "age": (0.35, 1.0),
        "muscle": (0.1, 0.9),
        "weight": (0.1, 0.9),
        "height": (0.1, 0.9),
        "proportions": (0.25, 0.75),
    }
    return np.array([rng.uniform(*ranges.get(label, (0.3, 0.7))) for label in labels])


class Generator:
    """Per-process state: the body model and the EGL renderer."""

    def __init__(self, config: ModelConfig, style: PeopleStyle) -> None:
        from facing.model.synth.body import body_model
        from facing.model.synth.render import Renderer

        self.config = config
        self.style = style
        self.body = body_model()
        self.renderer = Renderer(FRAME_WIDTH, FRAME_HEIGHT, self.body.faces, int(self.body.model.template_vertices.shape[0]))
        self.backgrounds = load_backgrounds()

    def frames(self, seed: int, indices: list[int]) -> list[RenderedPerson]:
        """Each index's person rendered whole in a frame on a background, with their tight box and
        their θ as the camera sees them; the same seed and index give the same person."""
        from facing.model.synth.appearance import vertex_colours
        from facing.model.synth.camera import sample_camera
        from facing.model.synth.poses import sample_pose

        rngs = [np.random.default_rng([seed, i]) for i in indices]
        phenotypes = np.stack([sample_phenotypes(r, self.body.phenotype_labels) for r in rngs])
        poses = [sample_pose(r, self.style) for r in rngs]
        posed = self.body.pose(phenotypes, [p for _, p in poses])
        rendered = []
        for k, rng in enumerate(rngs):
            vertices = posed.vertices[k]
            camera = sample_camera(rng, float(vertices[:, 2].max()), FRAME_WIDTH, FRAME_HEIGHT)
            light = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.3, 1.5)])
            tint = np.clip(1 + rng.normal(0, 0.08, 3), 0.75, 1.2)
            props = sample_props(rng, poses[k][0], posed.bone_heads[k], self.body.bone_index, camera.eye) if self.style.props else []
            rgba = self.renderer.render(
                vertices, vertex_colours(self.body, rng, self.style), camera, light, tint, float(rng.uniform(0.3, 0.6)), props
            )
            alpha = rgba[..., 3:4].astype(np.float32) / 255.0
            frame = (rgba[..., :3] * alpha + background_patch(self.backgrounds, rng) * (1 - alpha)).astype(np.uint8)
            ys, xs = np.nonzero(rgba[..., 3])
            if len(xs) == 0:  # the camera missed the person (should not happen); draw again
                continue
            tight = np.array([xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1], dtype=np.float64)
            rendered.append(RenderedPerson(frame, tight, camera.theta_deg, poses[k][0], rng))
        return rendered

    def make(self, seed: int, indices: list[int]) -> list[Sample]:
        samples = []
        for person in self.frames(seed, indices):
            rng = person.rng
            box = jitter_boxes(person.box[None], 1, rng)[0] if rng.random() < 0.8 else person.box
            crop = cut_crop(degrade(person.frame, rng), box, self.config)
            samples.append(Sample(crop, person.theta_deg, person.pose))
        return samples


_worker: Generator | None = None


def _init_worker(config_json: str, style: str) -> None:
    global _worker
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    _worker = Generator(ModelConfig.from_json(config_json), STYLES[style])


def _make_chunk(args: tuple[int, list[int]]) -> list[Sample]:
    assert _worker is not None, "worker not initialised"
    return _worker.make(*args)


def generate(n: int, seed: int, config: ModelConfig, workers: int = 1, style: str = DEFAULT_STYLE) -> tuple[CropSet, list[str]]:
    chunks = [(seed, list(range(i, min(n, i + CHUNK)))) for i in range(0, n, CHUNK)]
    results: list[Sample] = []
    progress = tqdm(total=n, desc="rendering people", unit="img")
    if workers <= 1:
        _init_worker(config.to_json(), style)
        for chunk in chunks:
            results += _make_chunk(chunk)
            progress.update(len(chunk[1]))
    else:
        with multiprocessing.get_context("spawn").Pool(workers, initializer=_init_worker, initargs=(config.to_json(), style)) as pool:
            for samples in pool.imap(_make_chunk, chunks):
                results += samples
                progress.update(CHUNK)
    progress.close()
    theta = np.array([s.theta_deg for s in results])
    crops = CropSet(np.stack([s.crop for s in results]), angle_to_class(theta), theta)
    return crops, [s.pose for s in results]


def contact_sheets(crops: CropSet, out: Path, per_class: int = 48, columns: int = 12, scale: int = 3) -> None:
    """One PNG per class: the first crops of that class, enlarged, for a person to look at."""
    out.mkdir(parents=True, exist_ok=True)
    size = crops.images.shape[1] * scale
    for k in range(8):
        chosen = np.flatnonzero(crops.labels == k)[:per_class]
        rows = (len(chosen) + columns - 1) // columns or 1
        sheet = np.zeros((rows * size, columns * size, 3), dtype=np.uint8)
        for i, index in enumerate(chosen):
            r, c = divmod(i, columns)
            sheet[r * size : (r + 1) * size, c * size : (c + 1) * size] = cv2.resize(
                crops.images[index], (size, size), interpolation=cv2.INTER_NEAREST
            )
        cv2.imwrite(str(out / f"class{k}_{45 * k:03d}deg.png"), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))


def save(crops: CropSet, poses: list[str], out: Path, config: ModelConfig, seed: int, seconds: float, style: str) -> None:
    images = out / "images"
    images.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "crops.npz", images=crops.images, labels=crops.labels, theta_deg=crops.theta_deg)
    with open(out / "manifest.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["path", "angle_deg", "class", "pose"])
        for i, (image, theta, label, pose) in enumerate(zip(crops.images, crops.theta_deg, crops.labels, poses)):
            name = f"images/{i:06d}.png"
            cv2.imwrite(str(out / name), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
            writer.writerow([name, f"{theta:.3f}", int(label), pose])
    (out / "config.json").write_text(
        json.dumps(
            {"n": len(crops), "seed": seed, "style": style, "seconds": round(seconds, 1), "model_config": json.loads(config.to_json())},
            indent=1,
        )
    )
    contact_sheets(crops, out / "sheets")


def load_synthetic(directory: Path) -> CropSet:
    with np.load(directory / "crops.npz") as data:
        return CropSet(data["images"], data["labels"], data["theta_deg"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="facing synth", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=20000, help="how many crops")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (one EGL context each)")
    parser.add_argument(
        "--style", choices=sorted(STYLES), default=DEFAULT_STYLE, help="how the people stand and dress (model/facing/model/synth/style.py)"
    )
    parser.add_argument("--input-size", type=int, default=32, help="side of the crops in pixels (the net's input; the paper: 32)")
    args = parser.parse_args(argv)
    if args.input_size < 8 or args.input_size % 4:
        parser.error(f"--input-size must be a multiple of 4 of at least 8, not {args.input_size}")
    config = ModelConfig(input_size=args.input_size)
    started = time.perf_counter()
    crops, poses = generate(args.n, args.seed, config, args.workers, args.style)
    seconds = time.perf_counter() - started
    save(crops, poses, args.out, config, args.seed, seconds, args.style)
    print(
        json.dumps(
            {"n": len(crops), "seconds": round(seconds, 1), "images_per_second": round(len(crops) / seconds, 1), "out": str(args.out)}
        )
    )


if __name__ == "__main__":
    main()
