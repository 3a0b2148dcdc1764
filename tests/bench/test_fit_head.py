"""facing train-head: the head trained on the training set, exported, loaded as the service loads it, with its card."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from facing.bench import fit_head
from facing.bench.eyelevel import Persons, load_sets, training_dir
from facing.model.cli import main as facing_main
from facing.service.perception.head import OrientationHead


def test_every_listed_repository_gets_one_kind_of_licence() -> None:
    counts = fit_head.licences(training_dir())
    table_rows = sum(
        1 for line in (training_dir() / "SOURCES.md").read_text().splitlines() if line.startswith("| ") and "/" in line.split("|")[1]
    )
    assert 99 <= sum(counts.values()) <= table_rows  # each repository once, however many batches list it
    assert counts["MIT"] > 0 and counts["no licence file"] > 0 and counts["non-commercial or research-only terms"] > 0


@pytest.mark.parametrize(
    ("first_line", "kind"),
    [
        ("MIT License", "MIT"),
        ('LICENSE: "MIT License"', "MIT"),
        ("(no licence file found)", "no licence file"),
        ("Attribution-NonCommercial 4.0 International", "non-commercial or research-only terms"),
        ("GNU LESSER GENERAL PUBLIC LICENSE", "GNU LGPL"),
        ("GNU GENERAL PUBLIC LICENSE", "GNU GPL or AGPL"),
        ("Apache License", "Apache 2.0"),
        ("Copyright (c) 2021, Someone", "other terms (a copyright line or custom text; SOURCES.md)"),
    ],
)
def test_a_licence_line_is_read_as_its_kind(first_line: str, kind: str) -> None:
    assert fit_head.licence_kind(first_line) == kind


def test_the_head_is_trained_exported_and_loaded_with_its_card(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    everyone = fit_head.load_sets

    def four_sources(directories: list[Path]) -> tuple[Persons, dict[str, np.ndarray]]:
        persons, images = everyone(directories)
        kept = list(dict.fromkeys(persons.source))[:4]
        return persons.subset(np.flatnonzero(np.isin(np.array(persons.source), kept))), images

    monkeypatch.setattr(fit_head, "load_sets", four_sources)
    assert facing_main(["train-head", "--variant", "H1", "--weight", "0.3", "--out", str(tmp_path)]) == 0
    head = OrientationHead.load(tmp_path / "orientation-head.onnx")
    assert (head.card.variant, head.card.weight, head.card.appearance) == ("H1", 0.3, False)
    card = (tmp_path / "HEAD.md").read_text()
    assert "weighing **0.3**" in card and "non-commercial" in card and "MIT" in card
    meta = json.loads(head.session.get_modelmeta().custom_metadata_map["facing.head"])
    assert meta["training"]["epochs"] == 60 and "eyelevel-train" in meta["data"]


@pytest.mark.parametrize(("args", "message"), [(["--variant", "H3"], "cannot be served"), (["--weight", "0"], "within")])
def test_a_head_that_cannot_be_served_is_refused_before_any_work(args: list[str], message: str, tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match=message):
        fit_head.main([*args, "--out", str(tmp_path)])


def test_any_number_of_sets_in_the_format_train_as_one(tmp_path: Path) -> None:
    # A second set of two people, in the training set's format, whose image has the same name as one
    # of the training set's: both stay, apart.
    first = training_dir()
    with (first / "labels.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))[:2]
    (tmp_path / "images").mkdir()
    shutil.copy(first / "images" / rows[0]["image"], tmp_path / "images" / rows[0]["image"])
    for r in rows:
        r["image"], r["source"] = rows[0]["image"], ""
    with (tmp_path / "labels.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    persons, images = load_sets([first, tmp_path])
    assert len(persons) == len(load_sets([first])[0]) + 2
    assert persons.source[-2:] == (tmp_path.name, tmp_path.name)  # a set without sources is its own
    assert len(images) == len(set(persons.image)) and all(name in images for name in persons.image)
