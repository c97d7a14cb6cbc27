"""Synthetic highway traffic from Eclipse SUMO (the ``sim`` extra), in the canonical table."""
