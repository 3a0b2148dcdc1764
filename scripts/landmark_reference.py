"""Run the original BlazePose TFLite model on input tensors: the reference for the bundled ONNX.

Run by the reference venv's python (``scripts/landmark-reference-venv``), never the service's:
``python landmark_reference.py INPUTS.npz OUTPUTS.npz [MODEL.tflite]``. INPUTS.npz holds
``inputs``, N × 256 × 256 × 3 float32 in [0, 1]; OUTPUTS.npz gets one array per model output,
by its name (``Identity``: N × 195, ``Identity_1``: N × 1, ``Identity_4``: N × 117, and the
mask and heatmaps), from the TFLite interpreter on one thread with its default (XNNPACK) kernels,
as MediaPipe runs it on a CPU.
"""

import sys
from pathlib import Path

import numpy as np

try:
    from tflite_runtime.interpreter import Interpreter
except ImportError:  # LiteRT, tflite-runtime's successor, has the same interpreter
    from ai_edge_litert.interpreter import Interpreter  # type: ignore[no-redef]

DEFAULT_MODEL = Path(sys.prefix) / "pose_landmark_full.tflite"  # the reference venv keeps it beside its python


def main(inputs_path: str, outputs_path: str, model_path: str = "") -> None:
    inputs = np.load(inputs_path)["inputs"].astype(np.float32)
    interpreter = Interpreter(model_path=model_path or str(DEFAULT_MODEL), num_threads=1)
    interpreter.allocate_tensors()
    (source,) = interpreter.get_input_details()
    if list(inputs.shape[1:]) != list(source["shape"][1:]):
        raise SystemExit(f"inputs are {inputs.shape}, the model takes {source['shape'].tolist()}")
    outputs: dict[str, list[np.ndarray]] = {detail["name"]: [] for detail in interpreter.get_output_details()}
    for tensor in inputs:
        interpreter.set_tensor(source["index"], tensor[None])
        interpreter.invoke()
        for detail in interpreter.get_output_details():
            outputs[detail["name"]].append(interpreter.get_tensor(detail["index"])[0].copy())
    np.savez_compressed(outputs_path, **{name: np.stack(values) for name, values in outputs.items()})


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
