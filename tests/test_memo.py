"""The exporters' size-bounded memo, and the mesh text kept in it."""

import numpy as np
import pytest

from fabgen.errors import ExportError
from fabgen.export import threemf
from fabgen.export.memo import SizedMemo


def test_the_memo_keeps_values_until_their_sizes_pass_its_limit_dropping_the_oldest():
    memo, calls = SizedMemo(100, lambda key, value: len(value)), []

    def compute(text):
        return lambda: calls.append(text) or text

    for text in ("a" * 20, "b" * 20, "c" * 20):
        memo.get(text[0], compute(text))
    assert memo.get("a", compute("never")) == "a" * 20 and len(calls) == 3  # kept: not recomputed
    memo.get("d", compute("d" * 25))
    memo.get("e", compute("e" * 25))  # 110 > 100: the oldest ("a") goes
    assert list(memo.entries) == ["b", "c", "d", "e"] and memo.held == 90
    assert memo.get("a", compute("a" * 20)) == "a" * 20 and calls[-1] == "a" * 20
    assert memo.held == sum(map(len, memo.entries.values())) <= memo.limit


def test_the_memo_neither_keeps_a_value_over_a_quarter_of_its_limit_nor_a_none():
    memo = SizedMemo(100, lambda key, value: len(value))
    assert memo.get("big", lambda: "x" * 26) == "x" * 26 and "big" not in memo.entries
    assert memo.get("none", lambda: None) is None and "none" not in memo.entries and memo.held == 0


def test_mesh_text_writes_negative_zero_as_zero_refuses_nan_and_is_kept_per_mesh(monkeypatch):
    vertices = np.array([[0.0, -0.0, 1.5], [2.0, 0.1, -3.25], [1e-17, 7.0, 0.0]])
    faces = np.array([[0, 1, 2]])
    text = threemf.mesh_xml(vertices, faces)
    assert '<vertex x="0" y="0" z="1.5"/>' in text and '<vertex x="1e-17" y="7" z="0"/>' in text
    assert '<vertex x="2" y="0.1" z="-3.25"/>' in text and '<triangle v1="0" v2="1" v3="2"/>' in text
    calls = []
    monkeypatch.setattr(threemf, "_mesh_text", lambda v, f: calls.append(1) or "mesh")
    monkeypatch.setattr(threemf, "_MESH_TEXT", SizedMemo(1000, lambda key, value: len(value)))
    assert threemf.mesh_xml(vertices, faces) == threemf.mesh_xml(vertices.copy(), faces) == "mesh"
    assert len(calls) == 1
    monkeypatch.undo()
    with pytest.raises(ExportError, match="non-finite"):
        threemf.mesh_xml(np.where(vertices == 7.0, np.nan, vertices), faces)
