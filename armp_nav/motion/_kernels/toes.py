"""Toe clearance against the scene surface, compiled (``ARMPConfig.toe_clearance``).

A toe is a sphere; the surface around it is sampled on ``TOE_RINGS`` x ``TOE_DIRS``
points (``SurfaceView.buckets`` rays): a landing toe that reaches into a riser or a box
face beside it is moved away from it (:func:`clear_toes`), a swing toe is lifted over
the edge (:func:`toe_reach`, used by the display step).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armp_nav.motion._kernels.queries import surface

TOE_RINGS = (1.0, 0.75, 0.5, 0.25)  # of the toe radius: where clear_toes samples the surface
TOE_DIRS = 8
TOE_COS = np.cos(2.0 * np.pi * np.arange(TOE_DIRS) / TOE_DIRS)
TOE_SIN = np.sin(2.0 * np.pi * np.arange(TOE_DIRS) / TOE_DIRS)


@njit(cache=True)
def toe_reach(x, y, z, r, ray_z, surf, q, z1, dirs):
    """The surface around a toe sphere (centre x, y, z, radius r) on ``TOE_RINGS`` x
    ``TOE_DIRS`` points: per direction the push (m) that takes its innermost sample the
    sphere reaches into out of the sphere (``dirs (D,)``, 0: none); returns the height
    the sphere's centre would need to clear every sample it reaches, as if the edge lay
    at the ring inside it (-inf: none). Both err on the safe side by up to a ring (r / 4)."""
    lift = -np.inf
    for k in range(TOE_DIRS):
        cx, cy = TOE_COS[k], TOE_SIN[k]
        dirs[k] = 0.0
        for m in range(len(TOE_RINGS)):
            rho = TOE_RINGS[len(TOE_RINGS) - 1 - m] * r  # inner rings first
            h = surface(-np.inf, x + rho * cx, y + rho * cy, ray_z, surf, q, z1)
            if not np.isfinite(h):
                continue
            dz = np.sqrt(max(r * r - rho * rho, 0.0))
            if h > z - dz + 1e-4:
                inner = max(rho - 0.25 * r, 0.0)  # the edge may lie as close as the ring inside
                lift = max(lift, h + np.sqrt(r * r - inner * inner))
                if dirs[k] == 0.0:
                    dirs[k] = r - rho + 0.25 * r + 1e-3  # the edge lies within 0.25 r inside this sample
    return lift


@njit(cache=True)
def clear_toes(feet, fg, shown, lock, ray_z, r, surf, q, z1):
    """Landing toes clear of the scene's edges (step 6 of ``ARMP.step``, with a scene
    surface and ``ARMPConfig.toe_clearance``): a stance foot that is not locked (it lands
    in this frame) whose sphere, on ``fg``, reaches into the surface around it -- a
    riser or a box face beside it, closer than its radius -- is moved horizontally away
    from the samples it reaches (up to 3 times). Locked feet stay where they stood;
    swing feet are lifted over edges by :func:`~armp_nav.motion._kernels.post.display` (after its reach pull-back)."""
    n = feet.shape[0]
    dirs = np.empty(TOE_DIRS)
    for i in range(n):
        for leg in range(4):
            if lock[i, leg] or not shown[i, leg]:
                continue
            for _ in range(3):
                x, y = feet[i, leg, 0], feet[i, leg, 1]
                lift = toe_reach(x, y, fg[i, leg] + r, r, ray_z[i], surf, q, z1, dirs)
                if lift == -np.inf:
                    break
                ux, uy, need = 0.0, 0.0, 0.0
                for k in range(TOE_DIRS):
                    if dirs[k] > 0.0:
                        ux -= dirs[k] * TOE_COS[k]
                        uy -= dirs[k] * TOE_SIN[k]
                        need = max(need, dirs[k])
                nrm = np.sqrt(ux * ux + uy * uy)
                if nrm < 1e-9:
                    break
                feet[i, leg, 0] = x + need * ux / nrm
                feet[i, leg, 1] = y + need * uy / nrm


