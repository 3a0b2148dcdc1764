"""Keep only some outputs of an ONNX model, and the part of the graph that computes them.

BlazePose's landmark model also computes a segmentation mask and heatmaps that the service does
not read; cut away, a run takes 15 ms instead of 26 ms on one thread. Usage:
``python onnx_keep_outputs.py MODEL.onnx OUTPUT [OUTPUT ...]`` (rewritten in place).
"""

import sys

import onnx
import onnx.utils


def main(path: str, outputs: list[str]) -> None:
    model = onnx.load(path)
    inputs = [i.name for i in model.graph.input if i.name not in {w.name for w in model.graph.initializer}]
    known = {o.name for o in model.graph.output}
    unknown = [name for name in outputs if name not in known]
    if unknown:
        raise SystemExit(f"{path}: no output {unknown}; it has {sorted(known)}")
    onnx.utils.extract_model(path, path, inputs, outputs)
    onnx.checker.check_model(onnx.load(path))
    print(f"kept {outputs} of {sorted(known)}, inputs {inputs}")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2:])
