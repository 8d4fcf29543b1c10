"""The shipped scene files (data only, no code).

This folder is the repository's ``scenes/``; a wheel installs it as the data package
``armp_nav._scenes`` (pyproject ``package-dir``) so :mod:`armp_nav.scenes.catalog` finds
it through :mod:`importlib.resources`.
"""
