"""Perception from a simulated depth camera: the sensor (:mod:`.model`, :mod:`.sensor`), the
estimator that sees only its images and nominal calibration (:mod:`.plane`, :mod:`.outline`,
:mod:`.estimator`), and the camera perception of the envs (:mod:`.perception`).
"""
