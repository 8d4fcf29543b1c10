"""Full-body physics tracking of planned motion: the paper's physical-validity check.

    from armp_nav import physics
    result = physics.track(frames, scene=None, config=physics.TrackConfig())
    result.report["feasible"], result.report["com_err_max_m"]

See :mod:`.track` (API, falls, report), :mod:`.world` (the physics as stated),
:mod:`.controller` (the tracking controllers), :mod:`.scenarios` (plans to track),
:mod:`.episode` (a navigation episode's recorded motion, tracked), :mod:`.audit` (what a
plan asks of any tracker: wrench, least joint torque, ballistic flight), :mod:`.video`
(an MP4 of a tracked run).
"""

from armp_nav.physics.plan import Plan, make_plan
from armp_nav.physics.track import TrackConfig, TrackResult, track


def tracking_plot(result, path, title: str = ""):
    """The paper-style tracking PNG of a :class:`TrackResult` (:mod:`.plot`; needs matplotlib)."""
    from armp_nav.physics.plot import tracking_plot as _plot

    return _plot(result, path, title)


__all__ = ["Plan", "TrackConfig", "TrackResult", "make_plan", "track", "tracking_plot"]
