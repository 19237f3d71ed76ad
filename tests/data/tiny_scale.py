"""A plugin module for the results tests: ``--plugin tests.data.tiny_scale`` registers a tiny experiment scale,
so that a stored result's command reruns in seconds."""

from lifelong.experiments import SCALES
from tests.helpers import tiny_scale

SCALES["tiny"] = tiny_scale(1, 256, 2, 1, 50)
