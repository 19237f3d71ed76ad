"""lifelong: train primitive robot skills once, keep them in a knowledge base, compose them for compound tasks."""

from lifelong.bench import bench_env

__all__ = ["bench_env"]
