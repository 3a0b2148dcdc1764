"""Store an ONNX model's float weights as float16 where that loses nothing, and cast them back.

MoveNet's TensorFlow.js weights and BlazePose's TFLite weights were published in float16, so
every float32 weight that tf2onnx writes is exactly a float16 value: stored as float16 behind a Cast node, the file halves and the
network is the same (ONNX Runtime folds the casts when it opens the session). A weight that a
float16 would change stays float32. Usage: ``python onnx_fp16.py MODEL.onnx`` (rewritten in place).
"""

import sys

import numpy as np
import onnx
from onnx import helper, numpy_helper


def main(path: str) -> None:
    model = onnx.load(path)
    graph = model.graph
    kept, casts = [], []
    for initializer in graph.initializer:
        weights = numpy_helper.to_array(initializer)
        with np.errstate(over="ignore"):  # a weight too large for float16 becomes inf, fails the check and stays float32
            halved = weights.astype(np.float16)
        if weights.dtype != np.float32 or weights.size < 16 or not np.array_equal(halved.astype(np.float32), weights):
            kept.append(initializer)
            continue
        stored = initializer.name + "_float16"
        kept.append(numpy_helper.from_array(halved, stored))
        casts.append(helper.make_node("Cast", [stored], [initializer.name], to=onnx.TensorProto.FLOAT, name=stored + "_cast"))
    del graph.initializer[:]
    graph.initializer.extend(kept)
    nodes = casts + list(graph.node)
    del graph.node[:]
    graph.node.extend(nodes)
    onnx.checker.check_model(model)
    onnx.save(model, path)
    print(f"{len(casts)} weights stored as float16")


if __name__ == "__main__":
    main(sys.argv[1])
