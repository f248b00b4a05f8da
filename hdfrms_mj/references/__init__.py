"""Reference trajectories theta_d(t) beyond the paper's sinusoids (see docs/scenarios.md)."""
