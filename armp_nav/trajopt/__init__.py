"""Motion library by single-rigid-body trajectory optimization (casadi + IPOPT).

Modules, each importing only those before it: :mod:`.terrain`, :mod:`.gaits` (contact
schedules), :mod:`.legs` (leg points and their clearance to the jump box, numpy and casadi),
:mod:`.check` (independent numpy re-check), :mod:`.srbd` (the optimization problem),
:mod:`.mirror` (left/right mirror images), :mod:`.library` (builder and file format), and
over a built file :mod:`.leg_report` (the leg report and its command) and :mod:`.plot`
(trajectory pictures). casadi is imported only when a solver is built.
"""
