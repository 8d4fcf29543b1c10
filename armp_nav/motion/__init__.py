"""ARMP: the learned autoregressive motion planner.

Modules: :mod:`.features` (the one feature layout), :mod:`.frames` (local <-> world),
:mod:`.dataset` (library -> training pairs), :mod:`.model` (MANN mixture of experts),
:mod:`.train` (``armp-nav train``), :mod:`.commands` (velocity / heading / path
targets), :mod:`.blending` (target trajectory blending), :mod:`.planner` (``ARMP``).
Nothing heavy is imported here.
"""
