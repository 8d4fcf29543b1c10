"""Register the environments with gymnasium (called once when ``armp_nav`` is imported).

Kept free of heavy imports: the env classes load only when ``gymnasium.make`` builds one.
A mistyped id gets gymnasium's own "did you mean" answer (its registry knows the ids).
"""

from __future__ import annotations

POINTNAV_ID = "armp_nav/PointNav-v0"
MAX_EPISODE_STEPS = 500  # Habitat PointNav's episode limit


def register_envs() -> None:
    """Register ``armp_nav/PointNav-v0`` (single env, with a vector entry point)."""
    import gymnasium

    if POINTNAV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=POINTNAV_ID,
        entry_point="armp_nav.sim.env:PointNavEnv",
        vector_entry_point="armp_nav.sim.vector:PointNavVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )


__all__ = ["register_envs", "POINTNAV_ID", "MAX_EPISODE_STEPS"]
