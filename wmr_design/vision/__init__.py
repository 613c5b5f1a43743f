"""Overhead camera: synthetic frames, detection of the robot and the obstacles, calibration.

- :mod:`wmr_design.vision.calibration`  pixel <-> floor mapping (default span or homography)
- :mod:`wmr_design.vision.render`       synthetic overhead frames (tests, examples, virtual robot)
- :mod:`wmr_design.vision.detect`       pose and obstacle polygons from a frame (paper 2.2)

This package imports OpenCV and numpy only (never scipy or matplotlib at import time).
"""
