"""Helpers every stage shares: read-only arrays, cross product, trigonometric resampling, number checks.

Nothing here knows about robots, studies or finite elements; every other package may import it.
"""
