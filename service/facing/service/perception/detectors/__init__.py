"""Person detectors, one module each (``hog``, ``haar``, ``movenet``, ``centernet``, ``yolo``): the
detector, its settings model and its ``DetectorSpec``; ``registry`` lists them and builds them."""
