"""The embodied-navigation environment: tasks, motion backends, rendering, frame dumps.

Modules: :mod:`~armp_nav.sim.config` (``EnvConfig``), :mod:`~armp_nav.sim.actions`
(action modes -> ``BodyCommand``), :mod:`~armp_nav.sim.state` (``RobotState``,
``StepOutcome``), :mod:`~armp_nav.sim.backends` (the registry of motion backends:
:mod:`~armp_nav.sim.teleport`, :mod:`~armp_nav.sim.armp_adapter`),
:mod:`~armp_nav.sim.tasks` (PointNav measures), :mod:`~armp_nav.sim.episodes`
(generator, Habitat json.gz), :mod:`~armp_nav.sim.core` (the step of n agents),
:mod:`~armp_nav.sim._kernels` (its compiled pieces), :mod:`~armp_nav.sim.env`
(gymnasium env), :mod:`~armp_nav.sim.vector` (batched vector env),
:mod:`~armp_nav.sim.render` (pybullet; the scene read by
:mod:`~armp_nav.sim.scene_geometry`), :mod:`~armp_nav.sim.raster` (the compiled egocentric
renderer), :mod:`~armp_nav.sim.sensors` (camera observations and spaces),
:mod:`~armp_nav.sim.video`, :mod:`~armp_nav.sim.registration`.
Importing this package loads none of them.
"""
