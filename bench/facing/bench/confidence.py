"""Issue 38's confidence: the declared variants by leave-one-source-out on the eye-level training
set, the chosen one fitted on all of it and measured once on the dev set; and ``facing fit-confidence``,
which writes the chosen calibration where the service loads it.

    python -m facing.bench --only confidence     # a minute or two
    facing fit-confidence                        # service/facing/service/models/confidence.json

Each person is answered twice, as the service can answer them: by the served route on their
labelled box (the net and the landmarks), and by the net alone (a person whose landmarks a frame's
budget did not read). The calibrations are fitted on both, and scored on the served answers.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facing.bench.eyelevel import (
    Models,
    Persons,
    breakdown_groups,
    default_dir,
    load_images,
    load_persons,
    net_probabilities,
    served_orientations,
    training_dir,
)
from facing.core.calibration import ConfidenceCalibration, confidence_score, reliability, risk_coverage
from facing.model.confidence import fit_logistic, fit_temperature, leave_one_source_out
from facing.service.perception.bundled import BUNDLED_CONFIDENCE
from facing.service.perception.confidence import save_calibration
from facing.service.perception.pipeline import Orientation, fused_orientation

VARIANTS = ("K0", "K1", "K2")  # docs/variants.md's order, the simpler first
TIE = 0.005  # within this much log loss, the simpler variant wins
COVERAGES = (0.3, 0.5, 0.7)
ECE_BINS = 10
BENCHMARKS = Path(__file__).resolve().parents[3] / "docs" / "benchmarks.json"


@dataclass(frozen=True)
class Answers:
    """People's answers as the service gives them before calibration: probabilities, K2's score,
    whether the class is right, and each answer's person."""

    probabilities: NDArray[np.float64]
    score: NDArray[np.float64]
    label: NDArray[np.int64]
    person: NDArray[np.int64]

    @classmethod
    def of(cls, orientations: Sequence[Orientation], persons: Persons) -> Answers:
        return cls(
            np.array([o.probabilities for o in orientations], dtype=np.float64),
            np.stack([score_of(o, float(b[3])) for o, b in zip(orientations, persons.box)]),
            np.asarray(persons.label, dtype=np.int64),
            np.arange(len(persons)),
        )

    @property
    def right(self) -> NDArray[np.bool_]:
        return np.asarray(np.argmax(self.probabilities, axis=1) == self.label)

    def take(self, index: NDArray[np.int64]) -> Answers:
        return Answers(self.probabilities[index], self.score[index], self.label[index], self.person[index])

    def join(self, other: Answers) -> Answers:
        return Answers(*(np.concatenate([getattr(self, f.name), getattr(other, f.name)]) for f in fields(Answers)))

    def confidence(self, calibration: ConfidenceCalibration) -> NDArray[np.float64]:
        return np.array([calibration.calibrated(p, s).max() for p, s in zip(self.probabilities, self.score)])


def score_of(orientation: Orientation, height_px: float) -> NDArray[np.float64]:
    return confidence_score(
        orientation.probabilities, orientation.landmark_deg, orientation.landmark_confidence, orientation.continuous_deg, height_px
    )


def answered(directory: Path, models: Models) -> tuple[Persons, Answers, Answers]:
    """A set's people, their served answers and their net-only answers, uncalibrated."""
    persons = load_persons(directory)
    images = load_images(directory, persons.image)
    served, _ = served_orientations(persons, images, models)
    net, _ = net_probabilities(persons, images, models.classifier)
    net_only = [fused_orientation(p, float(b[3]), None, 0.0, None) for p, b in zip(net, persons.box)]
    return persons, Answers.of(served, persons), Answers.of(net_only, persons)


def fit(kind: str, answers: Answers) -> ConfidenceCalibration:
    if kind == "K0":
        return ConfidenceCalibration()
    if kind == "K1":
        return fit_temperature(answers.probabilities, answers.label)
    return fit_logistic(answers.score, answers.right)


def measures(confidence: NDArray[np.float64], right: NDArray[np.bool_]) -> dict[str, Any]:
    """The calibration's figures: log loss of "right", ECE over equal-count bins, the surest shares' top-1."""
    c = np.clip(confidence, 1e-6, 1 - 1e-6)
    r = right.astype(np.float64)
    covered = risk_coverage(confidence, right, COVERAGES)
    return {
        "log loss": round(float(-np.mean(r * np.log(c) + (1 - r) * np.log(1 - c))), 4),
        "ECE": round(reliability(confidence, right, ECE_BINS).expected_calibration_error, 3),
        "mean confidence": round(float(confidence.mean()), 3),
        "top-1": round(float(r.mean()), 3),
        **{f"top-1 of the surest {int(share * 100)} %": round(covered[share], 3) for share in COVERAGES},
    }


def chosen(rows: Sequence[dict[str, Any]]) -> str:
    """The declared rule: the lowest log loss; within ``TIE`` of it, the simpler."""
    best = min(r["log loss"] for r in rows)
    return str(next(r["variant"] for r in rows if r["log loss"] <= best + TIE))


def diagram(confidence: NDArray[np.float64], right: NDArray[np.bool_]) -> list[dict[str, Any]]:
    """The reliability diagram: each decile of confidence, its mean confidence and its share right."""
    found = reliability(confidence, right, ECE_BINS)
    return [
        {"decile": k + 1, "people": int(n), "mean confidence": round(float(c), 3), "right": round(float(a), 3)}
        for k, (c, a, n) in enumerate(zip(found.confidence, found.accuracy, found.count))
    ]


def confidence_breakdown(persons: Persons, confidence: NDArray[np.float64], right: NDArray[np.bool_]) -> list[dict[str, Any]]:
    """Top-1 beside the mean confidence by the label's class, the person's height and source: where
    the confidence runs above or below how often the answers are right."""
    return [
        {
            "group": name,
            "persons": int(mask.sum()),
            "top-1": round(float(right[mask].mean()), 3),
            "mean confidence": round(float(confidence[mask].mean()), 3),
            "confidence − top-1": round(float(confidence[mask].mean() - right[mask].mean()), 3),
        }
        for name, mask in breakdown_groups(persons)
    ]


def fitted_on_training_set(kind: str, models: Models | None = None) -> tuple[ConfidenceCalibration, int]:
    """``kind`` fitted on all of the training set's served and net-only answers; the people it saw."""
    persons, served, net_only = answered(training_dir(), models or Models.bundled())
    return fit(kind, served.join(net_only)), len(persons)


def bench_confidence() -> dict[str, Any]:
    models = Models.bundled()
    started = time.perf_counter()
    persons, served, net_only = answered(training_dir(), models)
    both = served.join(net_only)
    rows = []
    for kind in VARIANTS:

        def fit_on(index: NDArray[np.int64], kind: str = kind) -> ConfidenceCalibration:
            return fit(kind, both.take(np.flatnonzero(np.isin(both.person, index))))

        loso = leave_one_source_out(persons.source, fit_on, lambda calibration, index: served.take(index).confidence(calibration))
        rows.append({"variant": kind, **measures(loso, served.right)})
    choice = chosen(rows)
    calibration = fit(choice, both)
    dev_persons, dev_served, dev_net = answered(default_dir(), models)
    dev_confidence = dev_served.confidence(calibration)
    # The dev set measures the choice once, beside the landed K0; the other variants are not run on it.
    dev_rows = [
        {"variant": kind, **measures(dev_served.confidence(fit(kind, both)), dev_served.right)} for kind in dict.fromkeys(("K0", choice))
    ]
    notes = {
        "persons": len(persons),
        "sources": len(set(persons.source)),
        "dev_persons": len(dev_persons),
        "chosen": choice,
        "calibration": asdict(calibration),
        "dev_net_only": measures(dev_net.confidence(calibration), dev_net.right),
        "seconds": round(time.perf_counter() - started, 1),
    }
    return {
        "confidence": rows,
        "confidence_dev": dev_rows,
        "confidence_dev_diagram": diagram(dev_confidence, dev_served.right),
        "confidence_dev_breakdown": confidence_breakdown(dev_persons, dev_confidence, dev_served.right),
        "confidence_notes": notes,
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="facing fit-confidence", description=__doc__.split("\n\n")[0])
    parser.add_argument("--variant", default=None, choices=VARIANTS, help="default: the one docs/benchmarks.json's run chose")
    parser.add_argument("--out", type=Path, default=BUNDLED_CONFIDENCE, help="the calibration file (JSON) to write")
    args = parser.parse_args(argv)
    kind = args.variant or recorded_choice()
    calibration, people = fitted_on_training_set(kind)
    save_calibration(
        calibration, args.out, f"fitted by facing fit-confidence on {people} people of ../shared/data/eyelevel-train, served and net-only"
    )
    print(f"wrote {args.out}: {json.dumps(asdict(calibration))}")
    return 0


def recorded_choice(benchmarks: Path = BENCHMARKS) -> str:
    """The variant the last ``--only confidence`` run chose (K0 where none ran)."""
    if not benchmarks.is_file():
        return "K0"
    notes = json.loads(benchmarks.read_text(encoding="utf-8")).get("confidence_notes") or {}
    return str(notes.get("chosen", "K0"))


if __name__ == "__main__":
    raise SystemExit(main())
