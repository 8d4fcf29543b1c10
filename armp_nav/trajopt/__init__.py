"""Motion library by single-rigid-body trajectory optimization (casadi + IPOPT).

Modules: :mod:`.gaits` (contact schedules), :mod:`.terrain`, :mod:`.srbd` (the
optimization problem), :mod:`.check` (independent numpy re-check), :mod:`.library`
(builder and file format), :mod:`.plot` (trajectory pictures). casadi is imported
only when a solver is built.
"""
