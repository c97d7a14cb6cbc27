"""Evaluation: metrics of predictions against observed futures (metres)."""

from citf_core.evaluation.accumulate import MetricSums, evaluate_batches

__all__ = ["MetricSums", "evaluate_batches"]
