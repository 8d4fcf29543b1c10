"""Robots on many scenes, one network pass: :class:`MultiSceneARMP`.

    planners = MultiSceneARMP(ARMP.load())               # the model is loaded once
    planners.reset(position (n, 3), yaw (n,), scene=keys (n,), navmeshes={key: nm}, surfaces={key: s})
    frame = planners.step(VelocityCommands(v (n, 3)))    # frames of all n robots, in robot order
    planners.reset(position (k, 3), yaw (k,), index=rows, scene=keys (k,), ...)   # re-stand k robots,
                                                         # each on the scene it names (it may move)

The robots are grouped by scene; each group is an :class:`~armp_nav.motion.planner.ARMP`
of its own (its navmesh, scene surface, clearance cache, frame count) that shares the
model, the compiled network and the constants.  A frame runs every group's first
kernel (target, blend, features: ``ARMP._prepare``), then the network ONCE over the
rows of every group (their inputs concatenated), then every group's second kernel
(``ARMP._finish``) on its rows of the output.  Groups of at most
``ARMPConfig.compiled_max_batch`` robots (a lone robot, by default) run the compiled
float32 network instead, as a planner of that group alone would.

Why split and concatenate rather than one planner with per-robot navmesh indices: the
kernels stay those of one navmesh (``tests/test_motion_kernels.py``' replays
untouched), the concatenation is one copy of the (n, n_in) input, which the float32
cast needed anyway, and the extra kernel calls cost a few microseconds per group
(``benchmarks/vector_bench.py`` measures both at the same total batch).

Each robot's frames are those its scene's planner alone would give it, bit for bit:
the kernels work row by row and the network's rows do not depend on the batch
(:data:`~armp_nav.motion.planner.MIN_TORCH_ROWS`).  When a robot is re-stood on
another scene it leaves its group (the others keep walking undisturbed) and joins that
scene's group (made on first use; a group left empty is dropped).
"""

from __future__ import annotations

from typing import Any, Hashable

import numpy as np

from armp_nav.errors import InvalidCommandError, InvalidStartError
from armp_nav.motion.commands import VelocityCommands, as_commands
from armp_nav.motion.planner import ARMP, Frame, torch_forward
from armp_nav.motion.validate import check_reset

class _Group:
    """One scene's planner and its robots ``members (k,)`` (robot indices, ascending)."""

    __slots__ = ("key", "planner", "members", "navmesh", "surface")

    def __init__(self, key: Hashable, planner: ARMP, navmesh, surface) -> None:
        self.key, self.planner, self.navmesh, self.surface = key, planner, navmesh, surface
        self.members = np.zeros(0, np.int64)


class MultiSceneARMP:
    """``n`` robots on several scenes, one batched network pass per frame (module docstring).

    ``template`` is the planner whose model and config every group uses (it steps no
    robots itself)."""

    def __init__(self, template: ARMP) -> None:
        if not isinstance(template, ARMP):
            raise InvalidStartError(f"MultiSceneARMP needs an ARMP planner, got {type(template).__name__}")
        self.template = template
        self.model = template.model
        self.config = template.config
        self.groups: dict[Hashable, _Group] = {}
        self.scene_of: list[Hashable] = []
        self._n = 0
        self._row = np.zeros(0, np.int64)  # robot -> its row in its group
        self._X32 = np.zeros((0, 0), np.float32)
        self.t = 0.0

    @property
    def batch_size(self) -> int:
        return self._n

    # ------------------------------------------------------------------ reset
    def reset(self, position, yaw, scene, navmeshes: dict, surfaces: dict | None = None, index=None) -> Frame:
        """Stand every robot (``index`` None: ``position (n, 3)``, ``yaw (n,)``, ``scene``
        n scene keys) or robots ``index (k,)`` on the scenes ``scene`` (k keys) names.
        ``navmeshes`` / ``surfaces`` map a scene key to its navmesh / scene surface (a
        :class:`navmesh.raycast.SurfaceHeights` or None); only the keys used are read.
        Returns the frame of all robots (robot order)."""
        surfaces = surfaces or {}
        p = np.array(position, dtype=float)
        y = np.array(yaw, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidStartError(f"position must have shape (n, 3), got {p.shape}")
        keys = list(scene)
        if len(keys) != len(p) or y.shape != (len(p),):
            raise InvalidStartError(f"reset got {len(p)} positions, {y.size} yaws and {len(keys)} scene keys; "
                                    f"give one of each per robot")
        missing = [k for k in dict.fromkeys(keys) if k not in navmeshes]
        if missing:
            raise InvalidStartError(f"scene keys {missing} have no navmesh in navmeshes (keys {list(navmeshes)})")
        if index is None:
            self.groups = {}
            self._n = len(p)
            self.scene_of = keys
            self._row = np.zeros(self._n, np.int64)
            for key in dict.fromkeys(keys):
                members = np.array([i for i, k in enumerate(keys) if k == key], np.int64)
                g = self._new_group(key, navmeshes[key], surfaces.get(key))
                g.planner.reset(position=p[members], yaw=y[members], navmesh=g.navmesh, scene=g.surface)
                g.members = members
                self._row[members] = np.arange(len(members))
            self.t = 0.0
            return self._frame()
        if self._n == 0:
            raise InvalidStartError("reset(index=...) needs a full reset first")
        idx = np.array(index, dtype=np.int64).reshape(-1)
        if idx.size != len(p) or idx.size == 0 or idx.min() < 0 or idx.max() >= self._n \
                or len(np.unique(idx)) != idx.size:
            raise InvalidStartError(f"index must hold {len(p)} distinct robot indices in [0, {self._n}), "
                                    f"got {idx.tolist()}")
        stay = [k for k, i in enumerate(idx.tolist()) if keys[k] == self.scene_of[i]]
        move = [k for k in range(idx.size) if k not in set(stay)]
        for key in dict.fromkeys(keys[k] for k in stay):  # re-stood on the scene they are on
            ks = [k for k in stay if keys[k] == key]
            g = self.groups[key]
            g.planner.reset(position=p[ks], yaw=y[ks], index=self._row[idx[ks]])
        if move:
            self._move(idx[move], p[move], y[move], [keys[k] for k in move], navmeshes, surfaces)
        return self._frame()

    def _new_group(self, key, navmesh, surface) -> _Group:
        g = self.groups[key] = _Group(key, self.template._spawn(), navmesh, surface)
        return g

    def _move(self, robots: np.ndarray, p: np.ndarray, y: np.ndarray, keys: list, navmeshes: dict,
              surfaces: dict) -> None:
        """Robots ``robots`` leave their groups and stand at ``p`` / ``y`` on scenes ``keys``."""
        for k, i in enumerate(robots.tolist()):  # check every start before anything changes
            check_reset(p[k], y[k], navmeshes[keys[k]], None, None)
            h = np.asarray(navmeshes[keys[k]].height_at(p[k:k + 1]), float).reshape(-1)[0]
            if not np.isfinite(h):
                raise InvalidStartError(f"start {p[k].round(3).tolist()} (robot {i}) is off scene {keys[k]!r}'s "
                                        f"navmesh (no navigable surface within 0.5 m); snap it with navmesh.snap_point")
            p[k, 2] = float(h)
        moving = set(robots.tolist())
        for key in list(dict.fromkeys(self.scene_of[i] for i in moving)):
            g = self.groups[key]
            left = np.isin(g.members, robots)
            if left.all():
                del self.groups[key]
                continue
            g.planner._regroup(np.nonzero(~left)[0], np.zeros((0, 3)), np.zeros(0))
            g.members = g.members[~left]
        for i, key in zip(robots.tolist(), keys):
            self.scene_of[i] = key
        for key in dict.fromkeys(keys):
            ks = [k for k in range(len(keys)) if keys[k] == key]
            g = self.groups.get(key)
            if g is None:
                g = self._new_group(key, navmeshes[key], surfaces.get(key))
                g.planner.reset(position=p[ks], yaw=y[ks], navmesh=g.navmesh, scene=g.surface)
                g.members = robots[ks]
            else:
                g.planner._regroup(np.arange(len(g.members)), p[ks], y[ks])
                g.members = np.concatenate([g.members, robots[ks]])
        for g in self.groups.values():  # members ascending: the group's rows in robot order
            order = np.argsort(g.members, kind="stable")
            if not np.array_equal(order, np.arange(len(order))):
                g.planner._regroup(order, np.zeros((0, 3)), np.zeros(0))
                g.members = g.members[order]
            self._row[g.members] = np.arange(len(g.members))

    # ------------------------------------------------------------------ step
    def step(self, command) -> Frame:
        """Advance every robot one frame under ``command`` (one for all, a list of n, or a
        :class:`VelocityCommands` of n rows): every group's first kernel, the network
        once over all their rows, every group's second kernel."""
        if self._n == 0:
            raise InvalidStartError("call reset(...) before step()")
        groups = list(self.groups.values())
        if len(groups) == 1:
            g = groups[0]
            return g.planner._finish(self._network([g], [g.planner._prepare(command)])[0])
        if isinstance(command, VelocityCommands):
            if len(command) != self._n:
                raise InvalidCommandError(f"got VelocityCommands of {len(command)} rows for {self._n} robots; "
                                          f"give one row per robot")
            # the rows were checked as one command: each group's go straight to its targets
            inputs = [g.planner._pre(g.planner._velocity_array_targets(command.v[g.members])) for g in groups]
        else:
            cmds = as_commands(command, self._n)
            inputs = [g.planner._prepare([cmds[i] for i in g.members.tolist()]) for g in groups]
        for g, Y in zip(groups, self._network(groups, inputs)):
            g.planner._finish(Y, frame=False)
        return self._frame()

    def _network(self, groups: list, inputs: list) -> list:
        """The network's output for each group's input: one torch pass over the rows of
        every group larger than ``compiled_max_batch``, the compiled network for the others."""
        cmb = self.config.compiled_max_batch
        big = [k for k, g in enumerate(groups) if len(g.members) > cmb]
        outputs: list[Any] = [None] * len(groups)
        if big:
            rows = sum(len(groups[k].members) for k in big)
            if self._X32.shape != (rows, inputs[big[0]].shape[1]):
                self._X32 = np.empty((rows, inputs[big[0]].shape[1]), np.float32)
            if len(big) == 1:
                Y = torch_forward(self.model, inputs[big[0]])
            else:
                np.concatenate([inputs[k] for k in big], axis=0, out=self._X32, casting="unsafe")
                Y = torch_forward(self.model, self._X32)
            off = 0
            for k in big:
                m = len(groups[k].members)
                outputs[k] = Y[off:off + m]
                off += m
        for k, g in enumerate(groups):
            if outputs[k] is None:
                outputs[k] = g.planner._np_net(inputs[k])
        return outputs

    # ------------------------------------------------------------------ frames
    def _frame(self) -> Frame:
        """The groups' last frames as one in robot order (arrays (n, ...), copies)."""
        groups = list(self.groups.values())
        self.t = max(g.planner.t for g in groups)
        if len(groups) == 1:
            pl = groups[0].planner
            return pl._frame(pl._display.joints.copy(), pl._guards.events.copy(), pl._last_traj, pl._last_target)
        order = np.argsort(np.concatenate([g.members for g in groups]), kind="stable")  # robot -> concatenated row
        pls = [g.planner for g in groups]

        def rows(get):
            return np.concatenate([get(p) for p in pls])[order]

        return Frame(t=self.t, base_pos=rows(lambda p: p._display.base), base_quat=rows(lambda p: p._display.quat),
                     base_vel=rows(lambda p: p._robots.base_vel), base_angvel=rows(lambda p: p._robots.base_angvel),
                     feet_pos=rows(lambda p: p._display.feet), contacts=rows(lambda p: p._display.contacts),
                     joint_angles=rows(lambda p: p._display.joints), trajectory=rows(lambda p: p._last_traj),
                     target=rows(lambda p: p._last_target),
                     guard={k: np.concatenate([p._guard[k] for p in pls])[order] for k in pls[0]._guard},
                     guard_events=rows(lambda p: p._guards.events),
                     reach_guarded=rows(lambda p: p._display.reach_guarded), locked=rows(lambda p: p._display.locked),
                     jumping=rows(lambda p: p._jump_on), path_unreachable=rows(lambda p: p._path_bad & p._on_path))


__all__ = ["MultiSceneARMP"]
