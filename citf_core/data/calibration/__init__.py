"""Distributions that matter for prediction, measured the same way on real and simulated
tables: speed, acceleration, time headway, lane changes, speed oscillations."""
