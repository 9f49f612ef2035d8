"""Experiments on the simulated world: whole episodes headless, evaluation, data collection, reports, map metrics."""
