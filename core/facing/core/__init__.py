"""The torch-free core that the service, the benchmarks and training all import: the model's
configuration, the angle convention, the crop that feeds the net, the orientation metrics and the
ONNX classifier. Nothing here imports torch, the HTTP layer or training code."""
