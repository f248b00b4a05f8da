"""Closed-loop runs, scenarios and metrics."""
