"""The expert rule text: parsing, line-numbered errors, compilation to the
729 consequents (later rules override), and merging over a learned base."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from engine_c.rules import (
    RuleError,
    compile_rules,
    covered_rules,
    expert_text,
    merge_rules,
    parse_rules,
)

pytestmark = pytest.mark.no_c_engine  # the rule text is Python alone (engine_c/rules.py)


def index(*terms: int) -> int:
    return sum(t * 3 ** (5 - i) for i, t in enumerate(terms))


def test_expert_rules_compile_and_cover_everything() -> None:
    cons = compile_rules(expert_text())
    assert cons.shape == (729,) and cons.min() >= 1 and cons.max() <= 6
    assert len(set(cons.tolist())) == 6  # every action is used somewhere


def test_clauses_terms_and_override() -> None:
    text = """
    default mark            # everything
    if s1 is S and s3 is B then shoot
    if s1 is S and s3 is B and s6 is B then pass
    if s2 is M|B and s5 is * then 4
    """
    cons = compile_rules(text)
    assert cons[index(0, 0, 2, 0, 0, 0)] == 1  # shoot
    assert cons[index(0, 0, 2, 1, 1, 2)] == 3  # pass overrides shoot
    assert cons[index(0, 1, 2, 0, 0, 0)] == 4  # the later intercept line wins
    assert cons[index(2, 0, 0, 0, 0, 0)] == 6  # default
    assert covered_rules("if s1 is S then shoot").sum() == 243


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("default mark\nwhen s1 is S then shoot", 2, "starts with 'if'"),
        ("if s1 is S shoot", 1, "expected 'if CLAUSE"),
        ("if s7 is S then shoot", 1, "bad clause"),
        ("if s1 is X then shoot", 1, "unknown term 'X'"),
        ("\n\nif s1 is S then kick", 3, "unknown action 'kick'"),
        ("if s1 is S and s1 is B then shoot", 1, "s1 appears twice"),
        ("default", 1, "expected 'default ACTION'"),
        ("if s1 is S then 7", 1, "unknown action"),
    ],
)
def test_parse_errors_name_the_line(text: str, line: int, message: str) -> None:
    with pytest.raises(RuleError, match=message) as err:
        compile_rules(text)
    assert err.value.line == line and str(err.value).startswith(f"line {line}:")


def test_uncovered_rules_refused_without_base() -> None:
    with pytest.raises(RuleError, match="not covered"):
        compile_rules("if s1 is S then shoot")


@given(st.lists(st.integers(1, 6), min_size=729, max_size=729))
def test_merge_keeps_learned_outside_expert_rules(learned: list[int]) -> None:
    base = np.array(learned, dtype=np.uint8)
    text = "if s1 is B and s4 is B|M then clear\nif s6 is S and s1 is S then shoot"
    merged = merge_rules(base, text)
    mask = covered_rules(text)
    assert np.array_equal(merged[~mask], base[~mask])
    assert (merged[index(2, 0, 0, 2, 0, 1)] == 5) and (merged[index(0, 0, 0, 0, 0, 0)] == 1)
    assert np.array_equal(base, np.array(learned, dtype=np.uint8))  # input not modified


def test_merge_refuses_bad_base() -> None:
    with pytest.raises(ValueError, match="base"):
        merge_rules(np.zeros(729), "default mark")


def test_comments_and_blank_lines_ignored() -> None:
    assert parse_rules("# only a comment\n\n   \n") == []


@given(st.integers(0, 728), st.integers(1, 6))
def test_rule_line_sets_exactly_one_rule(j: int, action: int) -> None:
    """rule_line writes the rule grammar for one rule index: it parses back to that index
    alone (j = t1*243 + ... + t6) and that action."""
    from engine_c.rules import parse_line, rule_line

    rule = parse_line(rule_line(j, action), 1)
    assert rule is not None and rule.indices() == [j] and rule.action == action


@pytest.mark.parametrize(("j", "action"), [(-1, 1), (729, 1), (0, 0), (0, 7)])
def test_rule_line_refuses_out_of_range(j: int, action: int) -> None:
    from engine_c.rules import rule_line

    with pytest.raises(ValueError, match="outside"):
        rule_line(j, action)


def test_shipped_learned_rules_each_change_the_expert() -> None:
    """Every line of the shipped learned.rules sets one rule to an action other than the
    expert's (a line that changes nothing would be a stale record); the shipped default
    is the expert rule base with exactly those changes."""
    from engine_c.make_default import default_consequents, expert_consequents, learned_changes
    from engine_c.rules import learned_text

    lines = parse_rules(learned_text())
    expert = expert_consequents()
    changed = {j for r in lines for j in r.indices()}
    assert all(len(r.indices()) == 1 and expert[r.indices()[0]] != r.action for r in lines)
    assert len(changed) == len(lines)
    assert {j for j, _, _ in learned_changes()} == changed
    shipped = default_consequents()
    assert np.array_equal(np.flatnonzero(shipped != expert), sorted(changed))
