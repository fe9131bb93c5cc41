"""The reason codes of the γ map: one ``IntEnum``, stable values, the report's words."""

from __future__ import annotations

from postproc.optimise.plan import REASONS, Reason
from postproc.report.schema import load_schema


def test_reason_codes_keep_their_values_and_words():
    assert [(int(r), r.label) for r in Reason] == [
        (0, "feasible"),
        (1, "unreachable"),
        (2, "joint limit"),
        (3, "wrist singularity"),
        (4, "shoulder singularity"),
        (5, "elbow singularity"),
        (6, "joint step"),
        (7, "collision"),
    ]
    assert REASONS == tuple(r.label for r in Reason)


def _find(node, key):
    if isinstance(node, dict):
        if key in node:
            yield node[key]
        for v in node.values():
            yield from _find(v, key)
    elif isinstance(node, list):
        for v in node:
            yield from _find(v, key)


def test_the_report_schema_names_every_reason():
    schema = load_schema()
    map_cells = next(_find(schema, "map_cells"))
    assert tuple(map_cells["required"]) == REASONS
    point_reasons = [e for e in _find(schema, "enum") if "joint step" in e]
    assert point_reasons and all(tuple(e) == REASONS[1:] for e in point_reasons)
