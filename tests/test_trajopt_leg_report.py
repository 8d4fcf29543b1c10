"""The library leg report (armp_nav.trajopt.leg_report): jump phases and the command."""

from __future__ import annotations

import json

import numpy as np

from armp_nav.trajopt.leg_report import JUMP_PHASES, jump_phase_labels, main


def test_jump_phases_follow_the_contact_runs():
    down, up = [True] * 4, [False] * 4
    # 2 approach frames, then the jump: stance 3, flight 2, stance 2, flight 1, stance 2; then 2 after
    contacts = np.array([down] * 2 + [down] * 3 + [up] * 2 + [down] * 2 + [up] + [down] * 2 + [down] * 2)
    is_jump = np.zeros(len(contacts), bool)
    is_jump[2:12] = True
    want = (["approach"] * 2 + [JUMP_PHASES[0]] * 3 + [JUMP_PHASES[1]] * 2 + [JUMP_PHASES[2]] * 2
            + [JUMP_PHASES[3]] + [JUMP_PHASES[4]] * 2 + ["after"] * 2)
    assert list(jump_phase_labels(contacts, is_jump)) == want
    assert list(jump_phase_labels(contacts, np.zeros(len(contacts), bool))) == ["approach"] * len(contacts)


def test_report_command_on_a_library_without_box_trajectories(tmp_path, capsys):
    from test_fuzz_library import _arrays, _write

    a = _arrays()
    meta = json.loads(str(a["meta_json"]))
    meta[1]["terrain"] = dict(kind="flat", edges=[], rises=[], slope=[0.0, 0.0])  # no box: nothing to report
    a["meta_json"] = np.array(json.dumps(meta))
    path = _write(tmp_path / "lib.npz", a)
    out = tmp_path / "rep.json"
    assert main([path, "--no-pybullet", "--json", str(out)]) == 0
    assert json.loads(out.read_text()) == {"library": path, "trajectories": []}
    assert capsys.readouterr().out.count("\n") == 2  # the table's header lines only
