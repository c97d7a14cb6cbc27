"""Trajectory data: the canonical track table, source loaders and the SUMO generator.

See ``docs/data.md`` for sources, units and conventions.
"""
