"""ONNX Runtime sessions for the service's networks: on the CPU, with a fixed number of threads."""

from __future__ import annotations

from pathlib import Path

import onnxruntime as ort


def cpu_session(path: Path, threads: int) -> ort.InferenceSession:
    """A session on ``path``; ValueError, with ONNX Runtime's reason, where the file will not load."""
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    try:
        return ort.InferenceSession(str(path), sess_options=options, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own untyped errors for a missing or corrupt file
        raise ValueError(f"{path} is not a loadable ONNX model: {exc}") from exc
