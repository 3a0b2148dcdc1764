"""Facing: which way each person in a robot's camera view faces, and where to drive to see their face.

One import root over the project's folders (these are links to them): ``facing.core`` (torch-free:
config, angles, crops, the ONNX classifier), ``facing.service`` (perception, tracking, planning and
the HTTP layer), ``facing.model`` (training, evaluation, export; needs the ``train`` extra) and
``facing.client``.
"""

__version__ = "0.1.0"
