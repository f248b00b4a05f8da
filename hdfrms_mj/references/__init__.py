"""Reference trajectories theta_d(t): the paper's sinusoids and the user's own motions.

Kinds (a scenario's ``[reference]`` table, docs/scenarios.md): ``paper`` (the paper's three
sinusoids, :class:`controllers.measurement.SinusoidReference`, bit for bit as before),
``point-to-point`` and ``waypoints`` (joint moves, rest-to-rest quintics and quintic splines
through via points, :mod:`.paths`), ``tip-path`` (straight lines and arcs of the tip through
the rigid inverse kinematics, :mod:`.kinematics`) and ``csv`` (a table of samples,
:mod:`.samples`). Every kind but the paper's compiles to a
:class:`~.piecewise.PiecewiseReference` (breakpoints and quintic coefficients per joint), which
the compiled controller step evaluates (:func:`controllers.measurement.reference_step`).

The controller's layers use theta_d, its rate and its acceleration (no higher derivative):
every kind gives those three continuous, at rest at its start and end.

- :func:`~.table.parse_reference`: the checked table (a :class:`~.table.ReferenceSpec`);
  ``spec.build(preset, theta0)`` the reference;
- :mod:`.metrics`: RMS over the moves and the residual tip vibration after each stop.
"""
