"""Batch retargeting of datasets: items, the robot-motion file, the batch runner."""
