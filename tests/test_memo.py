"""A value kept beside an object lives as long as the object, and only for that object."""

from __future__ import annotations

import gc

from postproc.memo import IdentityMemo


class _Record:
    """Unhashable, like the run's frozen records that hold arrays."""

    __hash__ = None  # type: ignore[assignment]


def test_the_value_is_made_once_per_object_and_shared():
    memo: IdentityMemo[_Record, list[int]] = IdentityMemo()
    a, b = _Record(), _Record()
    va = memo.get(a, list)
    va.append(1)
    assert memo.get(a, list) is va and va == [1]
    assert memo.get(b, list) is not va and len(memo) == 2


def test_the_value_goes_with_its_object_and_a_new_object_never_sees_it():
    memo: IdentityMemo[_Record, list[int]] = IdentityMemo()
    a = _Record()
    memo.get(a, list).append(1)
    del a
    gc.collect()
    assert len(memo) == 0
    for _ in range(50):  # new objects, some at the old one's address: each starts empty
        assert memo.get(_Record(), list) == []
    gc.collect()
    assert len(memo) == 0
