"""``citf report``: docs/results.md and figures from evaluation JSONs."""
