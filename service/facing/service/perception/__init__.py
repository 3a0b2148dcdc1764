"""Perception: the people in a frame and which way each faces.

Owns the detectors (``detectors/``: ``hog``, ``haar``, ``movenet``, ``centernet``, ``yolo``, listed
once in ``registry``), the decoded frame (``imaging``), detection in strips (``strips``), θ from
keypoints (``keypoint_orientation``) and from 3D landmarks (``landmarks``, ``landmark_orientation``),
and the frame's pipeline that cuts the crops, runs the net and fuses the sources (``pipeline``).
May import ``facing.core`` only.
"""
