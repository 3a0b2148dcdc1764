"""The torch-free core that every room of the service, the benchmarks and training import: the
model's configuration, the angle convention, the crop that feeds the net, the orientation metrics,
the ONNX classifier, camera geometry, person boxes and the errors bad input raises. Nothing here
imports anything else of ours, torch, the HTTP layer or training code."""
