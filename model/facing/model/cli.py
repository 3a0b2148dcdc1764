"""``facing``: the training side's one command.

facing synth --n 20000 --out data/synth       synthetic people (model/facing/model/synth/generate.py)
facing train --out runs/paper                 train and select (model/facing/model/train.py)
facing export runs/paper/checkpoint.pt        ONNX model and card (model/facing/model/export.py)
facing train-head                             the learned head over the route, ONNX and card (bench/facing/bench/fit_head.py)
facing fit-confidence                         the answers' confidence calibration, JSON (bench/facing/bench/confidence.py)
facing eval service/facing/service/models/orientation.onnx --out runs/eval   the paper's tables (model/facing/model/evaluate.py)
facing baselines --out runs/baselines         HOG + SVM, linear and Gaussian (model/facing/model/baselines.py)
"""

from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "synth": "facing.model.synth.generate",
    "train": "facing.model.train",
    "export": "facing.model.export",
    # Its inputs are what the served models compute, so it lives with the benchmarks that run them.
    "train-head": "facing.bench.fit_head",
    "fit-confidence": "facing.bench.confidence",
    "eval": "facing.model.evaluate",
    "baselines": "facing.model.baselines",
}


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help") or args[0] not in COMMANDS:
        print(__doc__.strip(), file=sys.stderr if args and args[0] not in ("-h", "--help") else sys.stdout)
        return 0 if args and args[0] in ("-h", "--help") else 2
    # Import only the command asked for: `facing eval` on an ONNX file needs no renderer.
    importlib.import_module(COMMANDS[args[0]]).main(args[1:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
