"""Run-time outputs: plots, videos."""
