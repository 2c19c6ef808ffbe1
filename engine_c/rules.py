"""The expert rule base in a readable text form, compiled to the 729 consequents.

One rule a line, in the spirit of fuzzylite's FLL::

    # a comment
    default mark
    if s1 is S and s3 is B then shoot
    if s4 is B|M and s1 is B then clear

``s1``..``s6`` are the state variables (Eq 20-25), terms ``S``, ``M``, ``B``;
``*`` or an omitted variable means any term, ``S|M`` either term. A rule
sets the consequent of every one of the 729 rules its antecedent covers;
later lines override earlier ones; ``default ACTION`` covers all 729.
Actions: shoot, dribble, pass, intercept, clear, mark (or 1..6).
Rule index j = t1*243 + t2*81 + t3*27 + t4*9 + t5*3 + t6 (as csrc/fis.h).
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ACTIONS = ("shoot", "dribble", "pass", "intercept", "clear", "mark")
TERMS = {"S": 0, "M": 1, "B": 2}
N_RULES = 729
EXPERT_RULES_PATH = Path(__file__).resolve().parent / "data" / "expert.rules"
LEARNED_RULES_PATH = Path(__file__).resolve().parent / "data" / "learned.rules"
TERM_NAMES = tuple(TERMS)  # index -> "S", "M", "B"

_CLAUSE = re.compile(r"^s([1-6])\s+is\s+(\S+)$")


class RuleError(ValueError):
    """A rule text that does not parse; the message names the line."""

    def __init__(self, line: int, message: str) -> None:
        super().__init__(f"line {line}: {message}")
        self.line = line


@dataclass(frozen=True)
class Rule:
    terms: tuple[frozenset[int], ...]  # allowed terms per input s1..s6
    action: int  # 1..6
    line: int

    def indices(self) -> list[int]:
        """The rule indices (0..728) this antecedent covers."""
        out = []
        for combo in itertools.product(*(sorted(t) for t in self.terms)):
            j = 0
            for term in combo:
                j = j * 3 + term
            out.append(j)
        return out


def _action(word: str, line: int) -> int:
    w = word.lower()
    if w in ACTIONS:
        return ACTIONS.index(w) + 1
    if w.isdigit() and 1 <= int(w) <= 6:
        return int(w)
    raise RuleError(line, f"unknown action {word!r} (expected one of {', '.join(ACTIONS)})")


def _terms(word: str, line: int) -> frozenset[int]:
    if word == "*":
        return frozenset(TERMS.values())
    parts = word.split("|")
    bad = [p for p in parts if p not in TERMS]
    if bad:
        raise RuleError(line, f"unknown term {bad[0]!r} (expected S, M, B, * or S|M)")
    return frozenset(TERMS[p] for p in parts)


def parse_line(text: str, line: int) -> Rule | None:
    """One line -> a Rule, or None for a blank or comment line."""
    body = text.split("#", 1)[0].strip()
    if not body:
        return None
    words = body.split()
    any_terms = frozenset(TERMS.values())
    if words[0] == "default":
        if len(words) != 2:
            raise RuleError(line, "expected 'default ACTION'")
        return Rule((any_terms,) * 6, _action(words[1], line), line)
    if words[0] != "if":
        raise RuleError(line, f"a rule starts with 'if' or 'default', not {words[0]!r}")
    match = re.match(r"^if\s+(.*?)\s+then\s+(\S+)$", body)
    if not match:
        raise RuleError(line, "expected 'if CLAUSE [and CLAUSE ...] then ACTION'")
    terms = [any_terms] * 6
    seen: set[int] = set()
    for clause in re.split(r"\s+and\s+", match.group(1)):
        m = _CLAUSE.match(clause.strip())
        if not m:
            raise RuleError(line, f"bad clause {clause.strip()!r} (expected 'sN is TERM', N 1..6)")
        var = int(m.group(1)) - 1
        if var in seen:
            raise RuleError(line, f"s{var + 1} appears twice")
        seen.add(var)
        terms[var] = _terms(m.group(2), line)
    return Rule(tuple(terms), _action(match.group(2), line), line)


def parse_rules(text: str) -> list[Rule]:
    rules = []
    for number, raw in enumerate(text.splitlines(), start=1):
        rule = parse_line(raw, number)
        if rule is not None:
            rules.append(rule)
    return rules


def compile_rules(text: str, base: np.ndarray | None = None) -> np.ndarray:
    """The (729,) uint8 consequents; later rules override earlier ones.

    Without ``base`` every one of the 729 rules must be covered (use a
    ``default`` line); with ``base`` uncovered rules keep its value."""
    if base is None:
        out = np.zeros(N_RULES, dtype=np.uint8)
    else:
        out = np.asarray(base).astype(np.uint8).copy()
        if out.shape != (N_RULES,) or out.min() < 1 or out.max() > 6:
            raise ValueError("base consequents must be (729,) actions 1..6")
    for rule in parse_rules(text):
        out[rule.indices()] = rule.action
    if base is None and (out == 0).any():
        first = int(np.flatnonzero(out == 0)[0])
        raise RuleError(0, f"rule {first} is not covered by any line (add a 'default' line)")
    return out


def covered_rules(text: str) -> np.ndarray:
    """(729,) bool: the rules some line of ``text`` sets (for q-value merges)."""
    mask = np.zeros(N_RULES, dtype=bool)
    for rule in parse_rules(text):
        mask[rule.indices()] = True
    return mask


def merge_rules(learned_consequents: np.ndarray, expert_text: str) -> np.ndarray:
    """Expert rules written over a learned rule base (the paper's conclusion)."""
    return compile_rules(expert_text, base=learned_consequents)


def expert_text() -> str:
    return EXPERT_RULES_PATH.read_text()


def learned_text() -> str:
    """The learned changes the shipped default plays over the expert rules (make_default)."""
    return LEARNED_RULES_PATH.read_text()


def rule_line(j: int, action: int) -> str:
    """The line that sets rule j (0..728) alone to action (1..6), e.g.
    'if s1 is S and s2 is S and s3 is B and s4 is M and s5 is S and s6 is B then dribble'."""
    if not 0 <= j < N_RULES:
        raise ValueError(f"rule index {j} is outside 0..{N_RULES - 1}")
    if not 1 <= action <= len(ACTIONS):
        raise ValueError(f"action {action} is outside 1..{len(ACTIONS)}")
    terms = [(j // 3 ** (5 - i)) % 3 for i in range(6)]  # j = t1*243 + ... + t6
    clauses = " and ".join(f"s{i + 1} is {TERM_NAMES[t]}" for i, t in enumerate(terms))
    return f"if {clauses} then {ACTIONS[action - 1]}"
