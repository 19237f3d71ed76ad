"""Measuring policies: trials of a policy in an arena, why a composition fails, and what kind a compound is."""
