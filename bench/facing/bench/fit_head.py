"""Train the learned orientation head on the whole eye-level training set, export it, write its card.

    facing train-head                                     # the chosen variant, into the bundled models
    python -m facing.bench.fit_head --variant H2 --weight 0.5 --out /tmp/head

The variant and its weight in the pool with the route are the ones ``docs/variants.md`` chose by
leave-one-source-out (``python -m facing.bench --only heads``); here the head is trained once on all
of ``../shared/data/eyelevel-train`` with the declared training (``facing.model.head.HeadTraining``),
written as ONNX (``orientation-head.onnx``), checked against the torch head it came from on every
training person through the service's own loader, and described in ``HEAD.md``: the data, its
licences, the training and the leave-one-source-out figures the choice was made by. It lives beside
the benchmarks because its inputs are what the served models compute (the net, the landmarks).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from facing.bench.eyelevel import Models, load_sets, training_dir
from facing.bench.heads import DESCRIPTIONS, H1_ROUTE, H1W_ROUTE, H2_ROUTE, H3_ROUTE, appearance_crops, pool_route, training_features
from facing.core.head_inputs import FEATURES
from facing.model.head import HeadInputs, HeadTraining, export_head_onnx, head_probabilities, train_head
from facing.service.perception.bundled import BUNDLED_HEAD, MODELS_DIR
from facing.service.perception.head import HEAD_METADATA_KEY, OrientationHead

# The choice docs/variants.md records (issue 37's second round, 2026-12-24): the variant and its pool weight.
CHOSEN_VARIANT, CHOSEN_WEIGHT = H1W_ROUTE, 0.25
SERVABLE = (H1_ROUTE, H1W_ROUTE, H2_ROUTE)  # H3 reads a layer of the landmark model the service does not expose
REPO = Path(__file__).resolve().parents[3]
BENCHMARKS = REPO / "docs" / "benchmarks.json"
PARITY_TOLERANCE = 1e-4


# The kinds of licence, by words their licence file's first line holds (checked in this order).
LICENCE_KINDS = (
    ("no licence file", ("no licence", "none at", "no license")),
    ("non-commercial or research-only terms", ("noncommercial", "non-commercial", "research", "terms and conditions", "end-user")),
    ("Creative Commons", ("creative commons", "attribution")),
    ("GNU LGPL", ("lesser general public",)),
    ("GNU GPL or AGPL", ("general public license",)),
    ("MIT", ("mit license", '"mit')),
    ("Apache 2.0", ("apache",)),
    ("BSD", ("bsd",)),
)


def licence_kind(first_line: str) -> str:
    text = first_line.lower()
    for kind, words in LICENCE_KINDS:
        if any(w in text for w in words):
            return kind
    return "other terms (a copyright line or custom text; SOURCES.md)"


def licences(directory: Path) -> Counter[str]:
    """How many of the set's repositories carry each kind of licence, by the licence columns of
    ``SOURCES.md``'s tables (whose layouts differ by batch); a repository counted once."""
    seen: dict[str, str] = {}
    header: list[str] = []
    for line in (directory / "SOURCES.md").read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            header = []
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not header:
            header = [c.lower() for c in cells]
        elif not set("".join(cells)) <= set("-: "):
            licence = " ".join(c for h, c in zip(header, cells) if "licen" in h)
            if re.fullmatch(r"[\w.-]+/[\w.-]+", cells[0]):
                seen.setdefault(cells[0], licence_kind(licence))
    return Counter(seen.values())


def loso_rows(variant: str, weight: float, benchmarks: Path = BENCHMARKS) -> list[dict[str, Any]]:
    """The leave-one-source-out rows the choice was made by: the served route, the head alone and the
    pool, from the round that measured the variant (the first, ``heads``, or the second, ``heads_prior``)."""
    if not benchmarks.is_file():
        return []
    report = json.loads(benchmarks.read_text(encoding="utf-8"))
    wanted = {"served", variant, pool_route(variant, weight)}
    for rows in (report.get("heads") or [], report.get("heads_prior") or []):
        if any(r["route"] == variant for r in rows):
            return [r for r in rows if r["route"] in wanted]
    return []


def card_text(
    variant: str,
    weight: float,
    training: HeadTraining,
    persons: int,
    sources: int,
    counts: Counter[str],
    rows: list[dict[str, Any]],
    parity: float,
    sets: Sequence[Path] = (),
) -> str:
    table = ""
    if rows:
        keys = [
            "route",
            "top-1 (all)",
            "within one class (all)",
            "balanced accuracy",
            "recall per class 0…7 (%)",
            "MAE continuous (°, answered)",
        ]
        table = "\n".join(
            ["| " + " | ".join(keys) + " |", "| " + " | ".join("---" for _ in keys) + " |"]
            + ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
        )
    licence_lines = "\n".join(f"- {name}: {n} {'repository' if n == 1 else 'repositories'}" for name, n in counts.most_common())
    mirrored_crop = ", the crop flipped" if variant == H2_ROUTE else ""
    return f"""# The learned orientation head (`orientation-head.onnx`)

Made by `facing train-head` (`python -m facing.bench.fit_head --variant {variant} --weight {weight:g}`) on
{time.strftime("%Y-%m-%d")}. {DESCRIPTIONS[variant]}. With `--landmarks.head true` (off by default: `docs/training.md` says
why) the service pools its eight probabilities with the
route's own (the net, the landmarks) log-linearly, the head weighing **{weight:g}**, for every person whose
landmarks are read, at eye level (`sources` then ends in `"head"`).
With a camera model that looks down on people (2.5 m up or higher) it is left out: it was neither trained nor
chosen on views from above.

## Data
Trained on {", ".join(f"`{os.path.relpath(d, REPO)}`" for d in sets) or "`../shared/data/eyelevel-train`"}: {persons} people in all.
`../shared/data/eyelevel-train` holds real people seen near eye level in images and video frames from
{sources} public repositories, each with a box and a hand label of the torso's direction
(`../shared/docs/orientation.md`), deduplicated against the dev set and the independent sets. Two labellers
agree on the class for 78 % of the people and within one class for 94 % (the set's README), so top-1 near
80 % is the ceiling any estimator can show against these labels. The set itself is not shipped.

**Licences** of the {sum(counts.values())} repositories `SOURCES.md` lists, by the first line of each one's licence file:
{licence_lines}

Many images inside those repositories come from research datasets with their own, often non-commercial,
terms (Market-1501, CUHK03, MOT17, KITTI, Cityscapes, CamVid, UCF101 and others): a head trained on them is
for research and evaluation until its data's terms are cleared for the use at hand.

## Training
Inputs per person: the 3D landmarks (world and image within the box, visibility, presence), the bundled net's
eight probabilities and the box's height and aspect ({FEATURES} numbers){", and the box at 64 × 128 through the CNN" if variant == H2_ROUTE else ""}.
Adam, learning rate {training.learning_rate:g}, {training.epochs} epochs, batch {training.batch}, weight decay
{training.weight_decay:g}, soft circular targets (σ = {training.sigma_deg:g}°), {training.hidden} hidden units,
seed {training.seed}{"; each person weighed by one over their class's share (with its mirror's), a uniform class prior" if training.uniform_prior else ""}; half of each batch mirrored (landmarks left↔right and x flipped, classes k ↔ (8 − k)
mod 8{mirrored_crop}). Nothing was tuned on the dev set.

## How it was chosen
By leave-one-source-out over the training set's {sources} sources (each head trained on the other sources and
scored on the one left out; `python -m facing.bench --only {"heads_prior" if variant == H1W_ROUTE else "heads"}`, `docs/variants.md`):

{table}

## Checks
The exported graph, run through the service's own loader (`OrientationHead`), gives the torch head's
probabilities on all {persons} training people within {parity:.1e} (tolerance {PARITY_TOLERANCE:g}).
"""


def fit(variant: str, weight: float, out: Path, directories: Sequence[Path] = ()) -> Path:
    """Train ``variant`` on the whole of the sets (by default the eye-level training set), export it
    into ``out`` with its card; the ONNX file's path."""
    if variant not in SERVABLE:
        raise SystemExit(f"variant {variant!r} cannot be served; choose one of {', '.join(SERVABLE)}")
    if not 0.0 < weight <= 1.0:
        raise SystemExit(f"--weight must be within (0, 1], got {weight}")
    directories = list(directories) or [training_dir()]
    persons, images = load_sets(directories)
    print(f"features of {len(persons)} people from the bundled models…", flush=True)
    features = training_features(persons, images, Models.bundled())
    crops = appearance_crops(persons, images) if variant == H2_ROUTE else None
    training = HeadTraining(uniform_prior=variant == H1W_ROUTE)
    print(f"training {variant} ({training.epochs} epochs)…", flush=True)
    net = train_head(HeadInputs.of(features, crops), persons.theta_deg, training)
    path = out / BUNDLED_HEAD.name
    meta = {
        "variant": variant,
        "weight": weight,
        "appearance": crops is not None,
        "features": FEATURES,
        "training": dataclasses.asdict(training),
        "data": f"{', '.join(d.name for d in directories)}: {len(persons)} people, {len(set(persons.source))} sources",
    }
    export_head_onnx(net, path, {HEAD_METADATA_KEY: json.dumps(meta)})
    head = OrientationHead.load(path)
    expected = head_probabilities(net, features, crops)
    exported = head.run(features, crops)
    parity = float(np.abs(exported - expected).max())
    if parity > PARITY_TOLERANCE:
        raise SystemExit(f"the exported head differs from the trained one by {parity:.2e} (> {PARITY_TOLERANCE:g})")
    counts = sum((licences(d) for d in directories if (d / "SOURCES.md").is_file()), Counter[str]())
    text = card_text(
        variant, weight, training, len(persons), len(set(persons.source)), counts, loso_rows(variant, weight), parity, directories
    )
    (out / "HEAD.md").write_text(text, encoding="utf-8")
    print(f"wrote {path} and {out / 'HEAD.md'} (parity {parity:.1e})")
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="facing train-head", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--variant", default=CHOSEN_VARIANT, choices=[H1_ROUTE, H1W_ROUTE, H2_ROUTE, H3_ROUTE], help="the declared head (docs/variants.md)"
    )
    parser.add_argument("--weight", type=float, default=CHOSEN_WEIGHT, help="the head's weight in the pool with the route, (0, 1]")
    parser.add_argument("--out", type=Path, default=MODELS_DIR, help="where the ONNX file and HEAD.md go (default: the bundled models)")
    parser.add_argument(
        "--data",
        type=Path,
        nargs="+",
        default=[],
        help="sets in the eye-level training set's format (labels.csv, images/), any number (default: ../shared/data/eyelevel-train)",
    )
    args = parser.parse_args(argv)
    fit(args.variant, args.weight, args.out, args.data)


if __name__ == "__main__":
    main()
