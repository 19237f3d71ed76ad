"""Numerics that every x86-64 CPU computes to the same bits, shared by the simulator, the learner and
composition: portable elementary functions, fixed-order products and numba's cache keys."""
