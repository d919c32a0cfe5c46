"""The named suites load, and the held-out suite shares no subject with the standard suite."""

import pytest

from eigenbody.evaluation import SUITES, load_suite


@pytest.mark.parametrize("name", SUITES)
def test_named_suite_loads_with_unique_case_ids(name):
    suite = load_suite(name)
    ids = [c.case_id for c in suite.cases]
    assert ids and len(set(ids)) == len(ids)


def test_heldout_subjects_are_not_the_standard_ones():
    held, std = load_suite("heldout"), load_suite("standard")
    assert len(held.cases) == 60  # 20 poses x subjects 5-7, clean
    assert {c.pose for c in held.cases} == {c.pose for c in std.cases}
    assert not {c.subject for c in held.cases} & {c.subject for c in std.cases}
    assert all(c.noise is None for c in held.cases)
