"""Episode files (Habitat PointNav ``.json.gz``) from hostile bytes: truncated, bit-flipped,
foreign, arbitrary JSON, a gzip bomb. ``episodes.read`` answers with a list of valid
episodes or an ``EpisodeFileError`` naming the file, never a raw traceback or a full memory."""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from armp_nav.errors import EpisodeFileError
from armp_nav.sim import episodes as ep

GOOD = [ep.Episode("a", "apartment", (1.0, 1.0, 0.0), 0.3, (5.0, 2.0, 0.0), 4.5),
        ep.Episode("b", "apartment", (2.0, 1.0, 0.0), -1.0, (6.0, 2.0, 0.0), 4.2)]
FUZZ = settings(max_examples=60, deadline=2000, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _answer(path):
    try:
        eps = ep.read(path)
    except EpisodeFileError as exc:
        assert str(path) in str(exc)
        return None
    for e in eps:  # what comes back is a valid episode
        ep.check_episode(e)
    return eps


@pytest.fixture(scope="module")
def good_bytes(tmp_path_factory):
    p = ep.save(tmp_path_factory.mktemp("eps") / "good.json.gz", GOOD)
    assert [e.episode_id for e in ep.read(p)] == ["a", "b"]
    return p.read_bytes()


@FUZZ
@given(data=st.data())
def test_truncated_and_flipped_files(tmp_path, good_bytes, data):
    raw = bytearray(good_bytes)
    cut = data.draw(st.integers(0, len(raw)))
    raw = raw[:cut]
    for i in data.draw(st.lists(st.integers(0, max(len(raw) - 1, 0)), max_size=4)) if raw else []:
        raw[i] ^= data.draw(st.integers(1, 255))
    p = tmp_path / "x.json.gz"
    p.write_bytes(bytes(raw))
    _answer(p)


json_values = st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
                           lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=12), c, max_size=4),
                           max_leaves=20)
episode_dicts = st.fixed_dictionaries({"episode_id": json_values | st.text(max_size=4), "scene_id": json_values,
                                       "start_position": json_values, "start_rotation": json_values,
                                       "goals": json_values, "info": json_values})


@FUZZ
@given(doc=st.one_of(json_values, st.fixed_dictionaries({"episodes": st.lists(episode_dicts, max_size=3)})))
def test_arbitrary_json(tmp_path, doc):
    p = tmp_path / "x.json.gz"
    p.write_bytes(gzip.compress(json.dumps(doc).encode()))
    _answer(p)


def test_a_gzip_bomb_is_refused_before_it_fills_memory(tmp_path, monkeypatch):
    monkeypatch.setattr(ep, "MAX_EPISODE_FILE_BYTES", 1 << 20)
    p = tmp_path / "bomb.json.gz"
    p.write_bytes(gzip.compress(b" " * (8 << 20)))  # 8 MiB of spaces in about 8 KB
    with pytest.raises(EpisodeFileError, match="MAX_EPISODE_FILE_BYTES"):
        ep.read(p)


def test_deeply_nested_json_is_a_typed_error(tmp_path):
    p = tmp_path / "deep.json"
    p.write_text("[" * 200_000 + "]" * 200_000)
    with pytest.raises(EpisodeFileError, match="deep.json"):
        ep.read(p)


def test_round_trip_is_exact(tmp_path):
    p = ep.save(tmp_path / "r.json.gz", GOOD)
    back = ep.read(p)
    assert [e.to_habitat() for e in back] == [e.to_habitat() for e in GOOD]
    assert ep.save(tmp_path / "r2.json.gz", back).read_bytes() == p.read_bytes()
    assert not list(tmp_path.glob("*.tmp*"))
    np.testing.assert_allclose(back[0].start_position, GOOD[0].start_position)
